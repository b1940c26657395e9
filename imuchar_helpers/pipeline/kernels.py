"""The chapters' Jupyter kernels: on IPC sockets in a private folder named after the chapter's process, their
own output in the chapter's log, and killed with their folder when a chapter is stopped.

A kernel's folder is ``imuchar-kernel-<pid of the chapter process>-<random>`` in TMPDIR, so a later build
removes the folders of a chapter process that was killed (:func:`kernel_owner` reads the pid back).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import tempfile
from pathlib import Path

#: The kernel socket folders of a build: ``imuchar-kernel-<pid of the chapter process>-<random>`` in TMPDIR.
KERNEL_PREFIX = "imuchar-kernel-"
_KERNEL_DIR = re.compile(rf"^{KERNEL_PREFIX}(\d+)-")


def kernel_folder() -> str:
    """A new private folder for a kernel's sockets and connection file, named after this process."""
    return tempfile.mkdtemp(prefix=f"{KERNEL_PREFIX}{os.getpid()}-")


def kernel_owner(name: str) -> int | None:
    """The pid of the chapter process a kernel folder named ``name`` belongs to; None for any other name."""
    match = _KERNEL_DIR.match(name)
    return int(match.group(1)) if match else None


#: The kernels this process started and has not shut down: socket folder -> kernel pid.
_LIVE_KERNELS: dict[str, int | None] = {}


def stop_kernels() -> None:
    """Kill the kernels this process started and remove their folders (a chapter stopped by SIGTERM or Ctrl-C:
    papermill's own shutdown never runs when its event loop is interrupted).
    """
    for folder, pid in list(_LIVE_KERNELS.items()):
        if pid:
            try:
                os.killpg(pid, signal.SIGKILL)  # the kernel leads its own session (jupyter_client starts it so)
            except OSError:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
        shutil.rmtree(folder, ignore_errors=True)
        _LIVE_KERNELS.pop(folder, None)


def kernel_manager_class(log: Path | None):
    """Kernels on IPC sockets in a private folder (no TCP ports open), their own output to the chapter's log."""
    from jupyter_client.manager import AsyncKernelManager

    class LocalKernelManager(AsyncKernelManager):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.transport = "ipc"
            self._socket_dir = kernel_folder()  # named after this process: a later build removes it if we are killed
            self.ip = str(Path(self._socket_dir) / "kernel")
            self.connection_file = str(Path(self._socket_dir) / "kernel.json")

        async def _async_launch_kernel(self, kernel_cmd, **kw):
            if log is not None:
                handle = open(log, "ab")  # the kernel's chatter ("[IPKernelApp] ..."), never the terminal
                kw.setdefault("stdout", handle)
                kw.setdefault("stderr", handle)
            try:
                launched = await super()._async_launch_kernel(kernel_cmd, **kw)
            finally:
                if log is not None:
                    handle.close()
            process = getattr(self.provisioner, "process", None)
            _LIVE_KERNELS[self._socket_dir] = getattr(process, "pid", None)
            return launched

        async def _async_cleanup_resources(self, restart: bool = False) -> None:
            await super()._async_cleanup_resources(restart=restart)
            shutil.rmtree(self._socket_dir, ignore_errors=True)
            _LIVE_KERNELS.pop(self._socket_dir, None)

    return LocalKernelManager
