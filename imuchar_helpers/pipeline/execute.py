"""One chapter: the cheap checks (the recording read into the cache the chapter opens, so a file its reader refuses
fails in a second, before a kernel starts), the notebook executed by papermill into a staging folder and rendered by
nbconvert, its files moved into place, and its outcome recorded.

A chapter that fails, from any exception, prints one line naming the run, the chapter and the reason,
records it for the index, keeps ``<chapter>.failed.ipynb``, writes the full traceback to
``.build/logs/<run>/<chapter>.log`` and leaves every earlier output in place.
"""

from __future__ import annotations

import functools
import logging
import re
import shutil
import sys
import time
import traceback
import warnings
from contextvars import ContextVar
from pathlib import Path

import imuchar_helpers.progress as progress
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.cache import cached_run, default_root
from imuchar_helpers.io.chapter_options import chapter_parameters
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import Run, find_run, load_manifest, notebook_of
from imuchar_helpers.io.outputs import atomic_write_bytes, atomic_write_text
from imuchar_helpers.io.reading import check_source
from imuchar_helpers.io.recording import read_parts
from imuchar_helpers.json_contract import skip_iri_grammar
from imuchar_helpers.pipeline.kernels import kernel_manager_class, stop_kernels
from imuchar_helpers.pipeline.messages import ChapterFailure, describe_failure, log_traceback, say
from imuchar_helpers.pipeline.paths import NOTEBOOKS, TEMPLATES, display_path, done_stamp, inputs_stamp, log_path
from imuchar_helpers.pipeline.records import read_status, record_outputs, withdraw, write_status

#: Chapters that read another chapter's metrics of the same run.
CHAPTER_NEEDS = {"05_gyro_model": ("02_allan_variance",)}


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
        logged = log_traceback(log, exc)
        reason = describe_failure(exc, None if isinstance(exc, ImucharError) or logged is None else logged)
        try:
            if withdraw(run_dir, chapter):  # the last good build's page, numbers and exports are no longer current
                reason += ("; its last good page and numbers are withdrawn to "
                           f"{display_path(Path(run_dir) / 'stale' / chapter)}")
            write_status(run_dir, chapter, "failed", reason)
        except OSError as write_error:
            if not isinstance(exc, OSError):
                reason += f"; it could not be recorded in {display_path(run_dir)} either ({write_error.strerror})"
        say(f"FAILED {label}: {reason}")
        return False
    finally:
        _LOG.reset(token)
    say(f"built  {label} -> {display_path(Path(run_dir) / (chapter + '.html'))}")
    return True


def _precheck(runs_path: Path, out_root: Path, run_id: str, chapter: str) -> Run:
    """The cheap checks before a kernel starts: the manifest entry, its layout, the CSV's path, the chapters it
    needs, and the file read into the cache.
    """
    run = find_run(load_manifest(runs_path), run_id, source=runs_path)
    if chapter not in run.chapters:
        raise ImucharError(f"{runs_path}: run '{run_id}' has no chapter '{chapter}'; "
                           f"its chapters are {', '.join(run.chapters)}")
    layout = load_layout(run.layout)
    if not (layout.format == "rosbag" and run.csv.is_dir()):  # a ROS 2 bag's folder: its reader checks what is inside
        check_source(run.csv, content=False)  # what the file holds is for the reader its layout names
    for need in CHAPTER_NEEDS.get(chapter, ()):
        if need in run.chapters and read_status(out_root / run_id, need)["status"] != "ok":
            raise ImucharError(f"{chapter} needs {need} of run '{run_id}', which did not build; "
                               "fix that chapter first (see its reason)")
    if not run.csv.is_dir():  # a ROS 2 bag's folder is read by its chapters directly, never cached
        _read_into_cache(run, layout, out_root)
    return run


def _read_into_cache(run: Run, layout, out_root: Path) -> None:
    """Read the run's file into the cache its chapters open (``$IMUCHAR_CACHE``, else ``OUT/.cache``).

    A file the reader refuses raises its one-line error here, before a kernel starts; a good one is
    converted once, and the chapter memory-maps it. The read's warnings are the chapter's to show, and so is the
    entry's CRC check (the chapter makes it on opening).
    """
    read = functools.partial(cached_run, root=default_root(out_root / run.id), check=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImucharWarning)
        read_parts(run.csv, layout, devices=run.devices, read=read)


def _execute(run: Run, runs_path: Path, out_root: Path, chapter: str) -> None:
    run_dir = out_root / run.id
    parameters = {"manifest": display_path(runs_path), "run_id": run.id, "report_dir": display_path(run_dir),
                  # the manifest's [runs.allan], [runs.vibration], [runs.model]
                  **chapter_parameters(run.options, chapter)}
    execute_notebook(chapter, run_dir, parameters, label=f"{run.id}/{chapter}")


def execute_notebook(chapter: str, run_dir: Path, parameters: dict, *, label: str) -> None:
    """Execute ``notebooks/<chapter>.ipynb`` with ``parameters`` (plus ``out_dir``, a staging folder) into ``run_dir``.

    The kernel works in this process's folder (the project root under make), so every path
    it reports reads as the build names it; its own output goes to the chapter's log. Raises
    ImucharError (the notebook's own one line) or ChapterFailure (any other exception, with
    its cell); the executed notebook of a failure is kept as ``<chapter>.failed.ipynb``.
    """
    skip_iri_grammar()  # nbformat validates with jsonschema: 1.5 s of grammar no notebook needs
    import papermill  # the notebook tools load only in a chapter's process

    staging = run_dir / ".staging" / chapter
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    executed = staging / f"{chapter}.ipynb"
    parameters = {**parameters, "out_dir": display_path(staging)}
    say(f"running {label} ...")
    logging.getLogger("papermill").setLevel(logging.CRITICAL)  # its errors are this function's to report
    failed = run_dir / f"{chapter}.failed.ipynb"
    try:
        try:
            with progress.Echo(staging.parent / f"{chapter}.progress", label):  # the kernel's step lines
                papermill.execute_notebook(
                    str(NOTEBOOKS / f"{notebook_of(chapter)}.ipynb"), str(executed), parameters=parameters,
                    cwd=str(Path.cwd()), kernel_name="python3", progress_bar=sys.stderr.isatty(), log_output=False,
                    report_mode=False, kernel_manager_class=kernel_manager_class(_LOG.get()),
                )
        except Exception as exc:
            if executed.is_file():
                atomic_write_bytes(failed, executed.read_bytes())
            raise _notebook_failure(exc, chapter, failed) from None
    except BaseException:  # a failure, SIGTERM (SystemExit) or Ctrl-C: no staging folder, no kernel left
        stop_kernels()
        _remove_staging(staging)
        raise
    try:
        page = render_html(executed)
        _place_outputs(staging, run_dir, chapter, page)
    finally:
        _remove_staging(staging)


def _notebook_failure(exc: Exception, chapter: str, failed: Path) -> Exception:
    """What a notebook's failure raises: its ImucharError's one line, or a ChapterFailure naming its cell (any other
    exception of the notebook, with its traceback) or the step (a kernel that died, a notebook that cannot be read).
    """
    from papermill.exceptions import PapermillExecutionError

    if not isinstance(exc, PapermillExecutionError):
        return ChapterFailure(type(exc).__name__, str(exc), f"running {chapter}",
                              "".join(traceback.format_exception(exc)))
    tb = re.sub(r"\x1b\[[0-9;]*m", "", "\n".join(exc.traceback or []))
    if exc.ename in ("ImucharError", "imuchar_helpers.errors.ImucharError"):
        error = ImucharError(exc.evalue)
        error.tb = tb
        return error
    where = f"cell {exc.exec_count} of {chapter}; the executed notebook is {display_path(failed)}"
    return ChapterFailure(exc.ename, exc.evalue, where, tb)


def _place_outputs(staging: Path, run_dir: Path, chapter: str, page: str) -> None:
    """Success: move the chapter's files into place (each an atomic rename), the notebook and page last."""
    executed = staging / f"{chapter}.ipynb"
    placed = []
    for path in sorted(staging.rglob("*")):
        if path.is_file() and path != executed:
            dest = run_dir / path.relative_to(staging)
            dest.parent.mkdir(parents=True, exist_ok=True)
            path.replace(dest)
            placed.append(dest.relative_to(run_dir).as_posix())
    executed.replace(run_dir / f"{chapter}.ipynb")
    (run_dir / f"{chapter}.failed.ipynb").unlink(missing_ok=True)
    atomic_write_text(run_dir / f"{chapter}.html", page)
    record_outputs(run_dir, chapter, placed + [f"{chapter}.ipynb", f"{chapter}.html"])


def _remove_staging(staging: Path) -> None:
    shutil.rmtree(staging, ignore_errors=True)
    try:
        staging.parent.rmdir()  # .staging itself, when no other chapter is staging
    except OSError:
        pass


def render_html(notebook: Path) -> str:
    """The executed notebook as one self-contained HTML page (images embedded, code folded, no CDN)."""
    skip_iri_grammar()
    import nbformat
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="imuchar", extra_template_basedirs=[str(TEMPLATES)])
    nb = nbformat.read(str(notebook), as_version=4)
    for cell in nb.cells:  # papermill gives its parameters cell a random id: the page would differ on every build
        if "injected-parameters" in cell.get("metadata", {}).get("tags", ()):
            cell["id"] = "injected-parameters"
    body, _ = exporter.from_notebook_node(nb)
    return body
