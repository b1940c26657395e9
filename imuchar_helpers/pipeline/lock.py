"""One build per OUT at a time: an exclusive lock on ``OUT/.build/lock``, which the kernel drops with its holder."""

from __future__ import annotations

import fcntl
import os
import sys
import time
from pathlib import Path

from imuchar_helpers.pipeline.paths import build_dir, display_path


class OutLock:
    """An exclusive lock on OUT (``OUT/.build/lock``, flock'd, holding the holder's pid).

    The kernel drops the lock when its holder exits, however it exits, so a killed build
    never leaves a stale lock. A second build waits, saying so.
    """

    def __init__(self, out_root: Path):
        self.path = build_dir(out_root) / "lock"
        self.handle = None

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.handle = open(self.path, "a+")
        try:
            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.handle.seek(0)
            holder = self.handle.read().strip() or "another process"
            sys.stderr.write(f"waiting: another build ({holder}) is writing {display_path(self.path.parents[1])}; "
                             "this one starts when it ends\n")
            sys.stderr.flush()
            fcntl.flock(self.handle, fcntl.LOCK_EX)
        self.handle.seek(0)
        self.handle.truncate()
        self.handle.write(f"pid {os.getpid()}, started {time.strftime('%H:%M:%S')}\n")
        self.handle.flush()
        return self

    def __exit__(self, *exc):
        self.handle.close()  # closing drops the flock
