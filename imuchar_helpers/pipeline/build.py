"""The report build, driven by the Makefile.

``python -m imuchar_helpers.pipeline report``   the whole build: lock OUT, plan, run the plan's make, index, summary
``python -m imuchar_helpers.pipeline plan``     writes OUT/.build/plan.mk and the input-digest stamps of every chapter
``python -m imuchar_helpers.pipeline chapter``  executes one chapter of one run (papermill) and renders it (nbconvert)
``python -m imuchar_helpers.pipeline merge``    merges one run's metrics.json
``python -m imuchar_helpers.pipeline fleet``    executes one lot's fleet chapter (06_fleet) after its runs' merges
``python -m imuchar_helpers.pipeline index``    writes OUT/index.html
``python -m imuchar_helpers.pipeline summary``  prints what was built and failed; exits 1 if anything failed

Nothing from a manifest is ever pasted into a makefile or a shell command: the plan
(``OUT/.build/plan.mk``) names only files inside ``OUT/.build`` (run ids are checked
against :data:`~imuchar_helpers.io.manifest.RUN_ID_RULE`), and the manifest's and the
report folder's paths reach each recipe through ``OUT/.build/context.json``.

A chapter is rebuilt when the sha256 of its inputs (the CSV, the layout, the run's
manifest entry, its datasheets, the notebook and the helpers) changes: the plan rewrites
``.build/inputs/<run>/<chapter>.sha256`` only when that digest changes, and the chapter's
target ``.build/done/<run>/<chapter>.ok`` depends on it. A chapter that fails, from any
exception, prints one line naming the run, the chapter and the reason, records it for the
index, keeps ``<chapter>.failed.ipynb``, writes the full traceback to
``.build/logs/<run>/<chapter>.log`` and leaves every earlier output in place.
"""

from __future__ import annotations

import argparse
import errno
import hashlib
import json
import os
import re
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
import traceback
from contextvars import ContextVar
from pathlib import Path

import imuchar_helpers.progress as progress
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.chapter_options import chapter_parameters
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import Run, find_run, load_manifest, notebook_of
from imuchar_helpers.io.outputs import atomic_write_bytes, atomic_write_text, canonical_json
from imuchar_helpers.io.reading import check_source
from imuchar_helpers.io.cache_store import process_alive
from imuchar_helpers.io.out_folder import check_out, mark_out
from imuchar_helpers.pipeline.report import PROJECT_ROOT, display_path, read_status, write_status
from imuchar_helpers.pipeline.freshness import front_page, inconsistent_runs, merge, tidy  # noqa: F401 - the build's steps
from imuchar_helpers.pipeline.jobs import (JOBS_ENV, MakeJobs, OutLock, _die_with_parent,  # noqa: F401 - re-exported
                                        _jobserver_fds, check_jobs, default_jobs, make_jobs)

NOTEBOOKS = PROJECT_ROOT / "notebooks"
TEMPLATES = Path(__file__).with_name("templates")
PACKAGE = Path(__file__).resolve().parents[1]
#: The helper files every chapter depends on: the whole package, every layer and subpackage.
HELPER_SUFFIXES = (".py", ".toml", ".j2", ".json")
#: Chapters that read another chapter's metrics of the same run.
CHAPTER_NEEDS = {"05_gyro_model": ("02_allan_variance",)}
#: The build's own folder inside OUT (the plan, stamps, logs, the lock).
BUILD_DIR = ".build"


def helper_sources() -> list[Path]:
    """Every source and data file of the package, recursively (so a new subpackage is tracked too)."""
    return sorted(p for p in PACKAGE.rglob("*") if p.is_file() and p.suffix in HELPER_SUFFIXES and "__pycache__" not in p.parts)


# ---------------------------------------------------------------------------------------------------------------
# Where things live in OUT


def build_dir(out_root: Path) -> Path:
    return Path(out_root) / BUILD_DIR


def inputs_stamp(out_root: Path, run_id: str, chapter: str) -> Path:
    return build_dir(out_root) / "inputs" / run_id / f"{chapter}.sha256"


def done_stamp(out_root: Path, run_id: str, chapter: str) -> Path:
    return build_dir(out_root) / "done" / run_id / f"{chapter}.ok"


def log_path(out_root: Path, run_id: str, chapter: str) -> Path:
    return build_dir(out_root) / "logs" / run_id / f"{chapter}.log"


# ---------------------------------------------------------------------------------------------------------------
# Input digests


class Digests:
    """sha256 of files, cached by (device, inode, size, mtime, ctime) so an unchanged file is not re-read.

    The ctime cannot be set by ``cp -p``, rsync or a restore, so a file replaced by other
    bytes with the same mtime still gets a new digest.
    """

    def __init__(self, cache_path: Path):
        self.cache_path = cache_path
        try:
            self.cache = json.loads(cache_path.read_text())
        except (OSError, ValueError):
            self.cache = {}
        self.used: dict = {}

    def of(self, path: Path) -> str:
        key = str(Path(path).absolute())
        try:
            st = os.stat(path)
        except OSError as exc:
            return f"unreadable:{exc.errno}"
        if stat.S_ISDIR(st.st_mode):  # a ROS 2 bag's folder: every file inside, by path and content
            from imuchar_helpers.io.cache import tree_sha256

            return tree_sha256(path, file_digest=self.of)
        if not stat.S_ISREG(st.st_mode):
            return f"not-a-file:{stat.S_IFMT(st.st_mode)}"  # never read a FIFO or a device
        signature = [st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns]
        cached = self.cache.get(key)
        if cached and cached[:5] == signature:
            digest = cached[5]
        else:
            try:
                digest = _sha256(path)
            except OSError as exc:
                return f"unreadable:{exc.errno}"
        self.used[key] = signature + [digest]
        return digest

    def save(self) -> None:
        if self.used != self.cache:
            atomic_write_text(self.cache_path, canonical_json(self.used))


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def _run_spec(run: Run) -> dict:
    spec = {k: v for k, v in run.__dict__.items() if k not in ("manifest", "lot")}  # the lot is the fleet chapter's input
    return json.loads(canonical_json(spec))


def chapter_digest(run: Run, chapter: str, digests: Digests, helpers: str) -> str:
    """sha256 over everything a chapter's result depends on."""
    parts = {
        "chapter": chapter,
        "run": _run_spec(run),
        "csv": digests.of(run.csv),
        "layout": digests.of(run.layout),
        "datasheets": {name: digests.of(path) for name, path in sorted(run.datasheets.items())},
        "notebook": digests.of(NOTEBOOKS / f"{notebook_of(chapter)}.ipynb"),
        "helpers": helpers,
    }
    return hashlib.sha256(canonical_json(parts).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------------------------
# The plan


def _make_quote(text: str) -> str:
    """``text`` as one shell word inside a makefile variable definition."""
    if "\n" in text or "\0" in text:
        raise ImucharError(f"{text!r} holds a line break or NUL; it cannot be passed to make")
    return shlex.quote(text).replace("$", "$$").replace("#", "\\#")


def plan(runs_path: Path, out_root: Path) -> Path:
    """Write ``OUT/.build/plan.mk``, the context file and every chapter's input-digest stamp; return the plan.

    The makefile names only files inside ``OUT/.build`` (run ids and chapter names, both
    checked); it is run from that folder.
    """
    out_root = check_out(out_root)
    runs = load_manifest(runs_path)
    folder = build_dir(out_root)
    folder.mkdir(parents=True, exist_ok=True)
    context = {"root": str(Path.cwd()), "runs": str(runs_path), "out": str(out_root)}
    _write_if_changed(folder / "context.json", canonical_json(context))
    digests = Digests(folder / "digests.json")
    helpers = hashlib.sha256("".join(f"{p.relative_to(PACKAGE)}:{digests.of(p)}\n" for p in helper_sources()).encode()).hexdigest()
    lines = [f"# Generated from the manifest by imuchar_helpers.pipeline plan; do not edit. Run from {BUILD_DIR}/.",
             f"PYTHON := {_make_quote(sys.executable)}", ""]
    merges = []
    from imuchar_helpers.pipeline.freshness import untrusted_stamps

    for run in runs:
        untrusted_stamps(out_root, run, run.chapters, done_stamp=done_stamp)
        chapter_targets = []
        for chapter in run.chapters:
            stamp = inputs_stamp(out_root, run.id, chapter)
            _write_if_changed(stamp, chapter_digest(run, chapter, digests, helpers) + "\n")
            target = f"done/{run.id}/{chapter}.ok"
            needs = " ".join(f"done/{run.id}/{dep}.ok" for dep in CHAPTER_NEEDS.get(chapter, ()) if dep in run.chapters)
            lines += [f"{target}: inputs/{run.id}/{chapter}.sha256 {needs}".rstrip(),
                      f"\t@$(PYTHON) -m imuchar_helpers.pipeline chapter --context context.json --run {run.id} --chapter {chapter}"]
            chapter_targets.append(target)
        merge = f"done/{run.id}/metrics.ok"
        lines += [f"{merge}: {' '.join(chapter_targets)}",
                  f"\t@$(PYTHON) -m imuchar_helpers.pipeline merge --context context.json --run {run.id}"]
        merges.append(merge)
    from imuchar_helpers.pipeline.fleet import lot_rules

    lot_lines, lot_targets = lot_rules(runs, out_root, digests, helpers)
    lines += lot_lines
    lines += ["", f"all: {' '.join(merges + lot_targets)}", ".PHONY: all", ""]
    digests.save()
    path = folder / "plan.mk"
    _write_if_changed(path, "\n".join(lines))
    return path


def _write_if_changed(path: Path, text: str) -> None:
    try:
        if path.read_text() == text:
            return
    except (OSError, UnicodeDecodeError):
        pass
    atomic_write_text(path, text)


def _say(message: str) -> None:
    """One line to stderr in a single write, so parallel chapters (make -j) never interleave mid-line."""
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


# ---------------------------------------------------------------------------------------------------------------
# One chapter


class ChapterFailure(Exception):
    """A chapter's notebook raised something other than the project's error (its type, message and cell)."""

    def __init__(self, ename: str, evalue: str, where: str, tb: str = ""):
        super().__init__(f"{ename}: {evalue}")
        self.ename, self.evalue, self.where, self.tb = ename, evalue, where, tb


#: What to do about the exceptions that are not the project's own, by errno and by type.
_ERRNO_FIXES = {
    errno.ENOSPC: "the disk is full: free some space or choose another OUT=",
    errno.EDQUOT: "the disk quota is used up: free some space or choose another OUT=",
    errno.EROFS: "the report folder is on a read-only disk: choose a writable OUT=",
    errno.EACCES: "permission denied: make the file readable and OUT writable, or choose another OUT=",
    errno.EPERM: "permission denied: make the file readable and OUT writable, or choose another OUT=",
    errno.ELOOP: "a symbolic link loop: point the manifest at the real file",
    errno.ENAMETOOLONG: "a file name is too long: shorten the run id or the path",
}
_ERRNO_WORDS = {"No space left on device": errno.ENOSPC, "Disk quota exceeded": errno.EDQUOT,
                "Read-only file system": errno.EROFS, "Permission denied": errno.EACCES,
                "Too many levels of symbolic links": errno.ELOOP, "File name too long": errno.ENAMETOOLONG}
_TYPE_FIXES = {
    "UnicodeDecodeError": "a file is not UTF-8 text: save it as UTF-8",
    "MemoryError": "the record does not fit in memory: split it into shorter runs or use a machine with more memory",
    "DeadKernelError": "the notebook's kernel died (often out of memory): split the record into shorter runs",
    "CellTimeoutError": "a cell ran too long: split the record into shorter runs",
    "ModuleNotFoundError": "the environment is incomplete: run make setup",
    "ImportError": "the environment is incomplete: run make setup",
}


def fix_for(ename: str, evalue: str, err: int | None = None) -> str:
    """The fix for an exception that is not the project's own (by errno, then by type), or a request for a report."""
    if err is None:
        err = next((code for words, code in _ERRNO_WORDS.items() if words in evalue), None)
        match = re.search(r"\[Errno (\d+)\]", evalue)
        err = int(match.group(1)) if err is None and match else err
    if err in _ERRNO_FIXES:
        return _ERRNO_FIXES[err]
    return _TYPE_FIXES.get(ename.rsplit(".", 1)[-1], "if the inputs are valid this is a bug in imuchar: report it with the log")


def describe_failure(exc: BaseException, log: Path | None) -> str:
    """One line for a chapter's failure: the project's own message, or the exception's type and message, where, and the fix."""
    if isinstance(exc, ImucharError):
        return str(exc)
    if isinstance(exc, ChapterFailure):
        text = f"{exc.ename}: {exc.evalue} ({exc.where}); {fix_for(exc.ename, exc.evalue)}"
    else:
        place = f" ({exc.filename})" if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in str(exc) else ""
        err = exc.errno if isinstance(exc, OSError) else None
        text = f"{type(exc).__name__}: {exc}{place}; {fix_for(type(exc).__name__, str(exc), err)}"
    if log is not None:
        text += f"; the full traceback is in {display_path(log)}"
    return " ".join(text.split())


def run_chapter(runs_path: Path, out_root: Path, run_id: str, chapter: str) -> bool:
    """Execute and render one chapter; True on success.

    Every failure, from any exception, is recorded (status, index reason, log, kept
    ``.failed.ipynb``) and printed as one line; nothing is raised but KeyboardInterrupt.
    This is the one function that runs a chapter (make's recipes and any other executor call it).
    """
    runs_path, out_root = Path(runs_path), Path(out_root)

    def work():
        run = _precheck(runs_path, out_root, run_id, chapter)
        _execute(run, runs_path, out_root, chapter)

    return run_recorded(out_root, run_id, chapter, work)


def run_recorded(out_root: Path, key: str, chapter: str, work) -> bool:
    """Run ``work()``, which builds ``OUT/<key>/<chapter>.html``, and record the outcome as every chapter's is.

    ``key`` is a run id, or ``lots/<slug>`` for a lot's fleet chapter; the status, log and
    stamps live under it as under a run's.
    """
    done = done_stamp(out_root, key, chapter)

    def attempt():
        done.unlink(missing_ok=True)
        work()

    def finished():
        stamp = inputs_stamp(out_root, key, chapter)
        atomic_write_text(done, stamp.read_text() if stamp.is_file() else "\n")

    return build_recorded(out_root / key, chapter, f"{key}/{chapter}", attempt,
                          log=log_path(out_root, key, chapter), on_success=finished)


_LOG: ContextVar[Path | None] = ContextVar("imuchar_chapter_log", default=None)


def build_recorded(run_dir: Path, chapter: str, label: str, work, *, log: Path | None = None, on_success=None) -> bool:
    """Run ``work()`` (which builds ``run_dir/<chapter>.html``) and record ok or the one-line failure; True on success.

    ``log`` (default ``run_dir/.logs/<chapter>.log``) receives the kernel's own output and,
    on a failure, the full traceback; the printed line names it when the cause was not an
    input fault. Any exception but KeyboardInterrupt is a recorded failure.
    """
    log = Path(log) if log is not None else Path(run_dir) / ".logs" / f"{chapter}.log"
    token = _LOG.set(log)
    try:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(f"{label}: started {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
        work()
        write_status(run_dir, chapter, "ok")
        if on_success is not None:
            on_success()
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        logged = _log_traceback(log, exc)
        reason = describe_failure(exc, None if isinstance(exc, ImucharError) or logged is None else logged)
        try:
            from imuchar_helpers.pipeline.freshness import withdraw

            if withdraw(run_dir, chapter):  # the last good build's page, numbers and exports are no longer current
                reason += f"; its last good page and numbers are withdrawn to {display_path(Path(run_dir) / 'stale' / chapter)}"
            write_status(run_dir, chapter, "failed", reason)
        except OSError as write_error:
            if not isinstance(exc, OSError):
                reason += f"; it could not be recorded in {display_path(run_dir)} either ({write_error.strerror})"
        _say(f"FAILED {label}: {reason}")
        return False
    finally:
        _LOG.reset(token)
    _say(f"built  {label} -> {display_path(Path(run_dir) / (chapter + '.html'))}")
    return True


def _log_traceback(log: Path, exc: BaseException) -> Path | None:
    """Append the full traceback to the chapter's log (or a temporary file when OUT cannot be written)."""
    text = getattr(exc, "tb", "") or "".join(traceback.format_exception(exc))
    for path in (log, None):
        try:
            if path is None:
                import tempfile

                fd, name = tempfile.mkstemp(prefix=f"imuchar-{log.parent.name}-{log.stem}-", suffix=".log")
                os.close(fd)
                path = Path(name)
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "a", encoding="utf-8") as handle:
                handle.write(text + "\n")
            return path
        except OSError:
            continue
    return None


def _precheck(runs_path: Path, out_root: Path, run_id: str, chapter: str) -> Run:
    """The cheap checks before a kernel starts: the manifest entry, its layout, the CSV's path, the chapters it needs."""
    run = find_run(load_manifest(runs_path), run_id, source=runs_path)
    if chapter not in run.chapters:
        raise ImucharError(f"{runs_path}: run '{run_id}' has no chapter '{chapter}'; its chapters are {', '.join(run.chapters)}")
    layout = load_layout(run.layout)
    if not (layout.format == "rosbag" and run.csv.is_dir()):  # a ROS 2 bag's folder: its reader checks what is inside
        check_source(run.csv, content=False)  # what the file holds is for the reader its layout names
    for need in CHAPTER_NEEDS.get(chapter, ()):
        if need in run.chapters and read_status(out_root / run_id, need)["status"] != "ok":
            raise ImucharError(f"{chapter} needs {need} of run '{run_id}', which did not build; fix that chapter first (see its reason)")
    return run


#: The kernels this process started and has not shut down: socket folder -> kernel pid.
_LIVE_KERNELS: dict[str, int | None] = {}


def stop_kernels() -> None:
    """Kill the kernels this process started and remove their folders (a chapter stopped by SIGTERM or Ctrl-C:
    papermill's own shutdown never runs when its event loop is interrupted)."""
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


def _kernel_manager_class(log: Path | None):
    """Kernels on IPC sockets in a private folder (no TCP ports open), their own output to the chapter's log."""
    from jupyter_client.manager import AsyncKernelManager

    class LocalKernelManager(AsyncKernelManager):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            from imuchar_helpers.pipeline.freshness import kernel_folder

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


def _execute(run: Run, runs_path: Path, out_root: Path, chapter: str) -> None:
    run_dir = out_root / run.id
    parameters = {"manifest": display_path(runs_path), "run_id": run.id, "report_dir": display_path(run_dir),
                  **chapter_parameters(run.options, chapter)}  # the manifest's [runs.allan], [runs.vibration], [runs.model]
    execute_notebook(chapter, run_dir, parameters, label=f"{run.id}/{chapter}")


def execute_notebook(chapter: str, run_dir: Path, parameters: dict, *, label: str) -> None:
    """Execute ``notebooks/<chapter>.ipynb`` with ``parameters`` (plus ``out_dir``, a staging folder) into ``run_dir``.

    The kernel works in this process's folder (the project root under make), so every path
    it reports reads as the build names it; its own output goes to the chapter's log. Raises
    ImucharError (the notebook's own one line) or ChapterFailure (any other exception, with
    its cell); the executed notebook of a failure is kept as ``<chapter>.failed.ipynb``.
    """
    import logging

    import papermill
    from papermill.exceptions import PapermillExecutionError

    staging = run_dir / ".staging" / chapter
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    executed = staging / f"{chapter}.ipynb"
    parameters = {**parameters, "out_dir": display_path(staging)}
    _say(f"running {label} ...")
    logging.getLogger("papermill").setLevel(logging.CRITICAL)  # its errors are this function's to report
    failed = run_dir / f"{chapter}.failed.ipynb"
    try:
        try:
            with progress.Echo(staging.parent / f"{chapter}.progress", label):  # the kernel's step lines
                papermill.execute_notebook(
                    str(NOTEBOOKS / f"{notebook_of(chapter)}.ipynb"), str(executed), parameters=parameters, cwd=str(Path.cwd()),
                    kernel_name="python3", progress_bar=sys.stderr.isatty(), log_output=False, report_mode=False,
                    kernel_manager_class=_kernel_manager_class(_LOG.get()),
                )
        except PapermillExecutionError as exc:
            if executed.is_file():
                atomic_write_bytes(failed, executed.read_bytes())
            tb = re.sub(r"\x1b\[[0-9;]*m", "", "\n".join(exc.traceback or []))
            if exc.ename in ("ImucharError", "imuchar_helpers.errors.ImucharError"):
                error = ImucharError(exc.evalue)
                error.tb = tb
                raise error from None
            where = f"cell {exc.exec_count} of {chapter}; the executed notebook is {display_path(failed)}"
            raise ChapterFailure(exc.ename, exc.evalue, where, tb) from None
        except Exception as exc:  # a kernel that died, a notebook that cannot be read, ...
            if executed.is_file():
                atomic_write_bytes(failed, executed.read_bytes())
            raise ChapterFailure(type(exc).__name__, str(exc), f"running {chapter}",
                                 "".join(traceback.format_exception(exc))) from None
    except BaseException:  # a failure, SIGTERM (SystemExit) or Ctrl-C: no staging folder, no kernel left
        stop_kernels()
        _remove_staging(staging)
        raise
    try:
        page = render_html(executed)
        # Success: move the chapter's files into place (each an atomic rename), the notebook and page last.
        placed = []
        for path in sorted(staging.rglob("*")):
            if path.is_file() and path != executed:
                dest = run_dir / path.relative_to(staging)
                dest.parent.mkdir(parents=True, exist_ok=True)
                path.replace(dest)
                placed.append(dest.relative_to(run_dir).as_posix())
        executed.replace(run_dir / f"{chapter}.ipynb")
        failed.unlink(missing_ok=True)
        atomic_write_text(run_dir / f"{chapter}.html", page)
        from imuchar_helpers.pipeline.freshness import record_outputs

        record_outputs(run_dir, chapter, placed + [f"{chapter}.ipynb", f"{chapter}.html"])
    finally:
        _remove_staging(staging)


def _remove_staging(staging: Path) -> None:
    shutil.rmtree(staging, ignore_errors=True)
    try:
        staging.parent.rmdir()  # .staging itself, when no other chapter is staging
    except OSError:
        pass


def render_html(notebook: Path) -> str:
    """The executed notebook as one self-contained HTML page (images embedded, code folded, no CDN)."""
    import nbformat
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="imuchar", extra_template_basedirs=[str(TEMPLATES)])
    nb = nbformat.read(str(notebook), as_version=4)
    for cell in nb.cells:  # papermill gives its parameters cell a random id: the page would differ on every build
        if "injected-parameters" in cell.get("metadata", {}).get("tags", ()):
            cell["id"] = "injected-parameters"
    body, _ = exporter.from_notebook_node(nb)
    return body


# ---------------------------------------------------------------------------------------------------------------
# The whole build: one per OUT at a time


def summary(runs_path: Path, out_root: Path) -> int:
    runs = load_manifest(runs_path)
    built = failed = skipped = 0
    for run in runs:
        states = [read_status(out_root / run.id, chapter)["status"] for chapter in run.chapters]
        if states and read_status(out_root / run.id, "metrics")["status"] in ("failed", "stale"):
            states.append("failed")
        if not states:
            skipped += 1
        elif "failed" in states:
            failed += 1
        elif all(s == "ok" for s in states):
            built += 1
        else:
            skipped += 1
    from imuchar_helpers.pipeline.fleet import lot_summary

    lots_line, lots_failed = lot_summary(runs, out_root)
    print(f"report: {built} run(s) built, {failed} failed, {skipped} not built{lots_line}; open {display_path(out_root / 'index.html')}")
    sys.stdout.flush()
    return 1 if failed or lots_failed else 0


def report(runs_path: Path, out_root: Path) -> int:
    """The whole build of ``make report``: lock OUT, plan, run the plan's make, regenerate the index, summarise.

    The plan's make runs in its own process group; it is stopped (SIGTERM to the group)
    when this build is interrupted or when the make that started it dies, even by
    ``kill -9``, so no orphaned build races the next one.
    """
    out_root = check_out(out_root)
    from imuchar_helpers.pipeline import distributed

    dask = distributed.settings()  # DASK, SCHEDULER and DASK_WORKERS checked before anything starts
    mark_out(out_root)
    parent = int(os.environ.get("IMUCHAR_PARENT_PID", "0") or 0)
    fds = _jobserver_fds()
    # Keep make's flags (-j, the jobserver) but none of the caller's variable definitions, which make would expand.
    jobs = make_jobs(os.environ.get("MAKEFLAGS", ""), os.environ.get(JOBS_ENV), jobserver_open=bool(fds))
    fds = fds if jobs.jobserver else ()
    with OutLock(out_root):
        from imuchar_helpers.pipeline import estimate

        tidy(runs_path, out_root)
        for line in estimate.estimate(runs_path, out_root):  # before it starts: how long each run should take
            _say(line)
        if dask.wanted:  # SCHEDULER=tcp://host:8786 or DASK=local: the chapters as Dask tasks
            return distributed.build_with_dask(runs_path, out_root, dask.scheduler, local=dask.local,
                                               workers=dask.workers, parent=parent)
        _say(f"jobs   {jobs.jobs or 'any number of'} chapter(s) at a time ({jobs.why})")
        for attempt in (1, 2):  # a second pass only for a run whose input changed between its chapters
            shutil.rmtree(build_dir(out_root) / "inconsistent", ignore_errors=True)
            status = _run_plan(plan(runs_path, out_root), jobs, fds, parent)
            if status == 130 or not inconsistent_runs(out_root):
                break
            _say("again  a run's input changed while it was built; its chapters are built again from one version")
        if status == 130:
            _say("report: stopped before it finished; run make report again")
            return 130
        runs = load_manifest(runs_path)
        _say(f"index  {display_path(front_page(runs, out_root))}")
        result = summary(runs_path, out_root)
        if status != 0:
            _say(f"report: the plan's make exited {status}; run make report again (the log of each chapter is in "
                 f"{display_path(build_dir(out_root) / 'logs')})")
            return status
        return result


def _run_plan(planned: Path, jobs: MakeJobs, fds: tuple[int, ...], parent: int) -> int:
    """Run the plan's make (``-k``: one run's failed target never stops the others); its exit status, 130 when stopped."""
    command = [os.environ.get("IMUCHAR_MAKE") or "make", "-s", "-k", "--no-print-directory", *jobs.arguments,
               "-C", str(planned.parent), "-f", planned.name, "all"]
    env = dict(os.environ)
    env["MAKEFLAGS"] = jobs.makeflags
    env.pop("MAKEOVERRIDES", None)
    env.pop("MFLAGS", None)
    child = subprocess.Popen(command, pass_fds=fds, env=env, start_new_session=True, preexec_fn=_die_with_parent)
    stop = threading.Event()
    stopped_at: list[float] = []

    def halt(*_):
        stopped_at.append(time.monotonic())
        stop.set()
        try:
            os.killpg(child.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass

    def watch():
        start_ppid = os.getppid()
        while not stop.wait(0.3):
            if os.getppid() != start_ppid or (parent and not process_alive(parent)):
                _say("stopping: the make that started this build is gone")
                halt()
                return

    previous = {sig: signal.signal(sig, halt) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        while True:
            try:
                status = child.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if stopped_at and time.monotonic() - stopped_at[0] > 10:
                    try:
                        os.killpg(child.pid, signal.SIGKILL)  # it did not stop when asked
                    except ProcessLookupError:
                        pass
    finally:
        stopped = stop.is_set()
        stop.set()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 130 if stopped else status


# ---------------------------------------------------------------------------------------------------------------
# The command line


def _paths(args) -> tuple[Path, Path]:
    """The manifest and OUT: from ``--context`` (the plan's recipes) or from ``--runs``/``--out``."""
    if args.context:
        context = json.loads(Path(args.context).read_text())
        os.chdir(context["root"])
        return Path(context["runs"]), Path(context["out"])
    runs = os.environ.get("IMUCHAR_RUNS") if args.runs is None else args.runs
    out = os.environ.get("IMUCHAR_OUT") if args.out is None else args.out
    runs = Path(runs) if runs else Path("data/runs.toml")
    if not str(runs).strip():
        raise ImucharError("RUNS is empty; give the run manifest, e.g. make report RUNS=data/runs.toml")
    return runs, check_out("reports" if out is None else out)


def _stop_on_sigterm() -> None:
    """SIGTERM and SIGHUP (the build stopping its plan's make) unwind like Ctrl-C, so a chapter removes its
    staging folder and kills its kernel instead of dying on the spot."""
    def stop(signum, _frame):
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.pipeline", description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("report", "plan", "chapter", "merge", "fleet", "index", "summary", "pdf"))
    parser.add_argument("--runs", help="the run manifest (default: $IMUCHAR_RUNS, else data/runs.toml)")
    parser.add_argument("--out", help="the report folder (default: $IMUCHAR_OUT, else reports)")
    parser.add_argument("--context", help="OUT/.build/context.json, written by plan (the plan's recipes)")
    parser.add_argument("--run", help="a run id (chapter, merge)")
    parser.add_argument("--chapter", help="a chapter notebook name (chapter)")
    parser.add_argument("--lot", help="a lot's report folder name, lots/<lot> (fleet)")
    args = parser.parse_args(argv)
    if args.command in ("chapter", "fleet", "merge"):
        _stop_on_sigterm()
    try:
        runs_path, out_root = _paths(args)
        if args.command == "report":
            return report(runs_path, out_root)
        if args.command == "plan":
            _say(f"plan   {display_path(plan(runs_path, out_root))}")
        elif args.command == "chapter":
            run_chapter(runs_path, out_root, args.run, args.chapter)
        elif args.command == "merge":
            merge(runs_path, out_root, args.run)
        elif args.command == "fleet":
            from imuchar_helpers.pipeline.fleet import run_fleet

            run_fleet(runs_path, out_root, args.lot)
        elif args.command == "pdf":
            from imuchar_helpers.pipeline.report import print_pdf, write_companion

            companion = write_companion(load_manifest(runs_path), out_root)
            _say(f"pdf    {display_path(print_pdf(companion, out_root / 'report.pdf'))}")
        elif args.command == "index":
            _say(f"index  {display_path(front_page(load_manifest(runs_path), out_root))}")
        else:
            return summary(runs_path, out_root)
    except ImucharError as exc:
        _say(f"error: {exc}")
        return 2
    except Exception as exc:  # never a traceback on the terminal: one line, the traceback in a log
        folder = build_dir(out_root) if "out_root" in locals() else Path(".")
        log = _log_traceback(folder / "logs" / f"{args.command}{'-' + args.run if args.run else ''}.log", exc)
        _say(f"error: {args.command}{' ' + args.run if args.run else ''}: {describe_failure(exc, log)}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
