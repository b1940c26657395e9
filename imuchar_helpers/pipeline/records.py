"""What a chapter leaves on record in its run's folder: its status, the files it placed, and its withdrawn outputs.

* **Status.** ``OUT/<run>/status/<chapter>.json`` holds ``ok``, ``failed`` or ``stale`` with the one-line
  reason; the merge's own is ``status/metrics.json``. A chapter without one is "not built".
* **Outputs of a chapter.** When a chapter succeeds, the files it placed in its run's folder are listed in
  ``OUT/<run>/status/<chapter>.outputs.json``; a file the previous build of the chapter wrote and this one did
  not (an export of a device no longer in the run) is removed. When a chapter fails, every file of its last
  good build (its page, notebook, metrics, tables, exports) is moved to ``OUT/<run>/stale/<chapter>/``: the
  front page strikes its link through as stale and no number of it reaches ``metrics.json``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from imuchar_helpers.io.outputs import atomic_write_text, canonical_json

#: The folder inside a run's report that holds the withdrawn outputs of its failed chapters.
STALE = "stale"


def read_status(run_dir: Path, chapter: str) -> dict:
    """The status record of ``chapter`` in ``run_dir`` (``{"status", "message"}``; "not built" without one)."""
    path = run_dir / "status" / f"{chapter}.json"
    try:
        status = json.loads(path.read_text())
    except (OSError, ValueError):
        return {"status": "not built", "message": ""}
    return status if isinstance(status, dict) and "status" in status else {"status": "not built", "message": ""}


def write_status(run_dir: Path, chapter: str, status: str, message: str = "") -> None:
    """Write the status record of ``chapter`` in ``run_dir``, atomically."""
    atomic_write_text(run_dir / "status" / f"{chapter}.json", canonical_json({"status": status, "message": message}))


def outputs_record(run_dir: Path, chapter: str) -> Path:
    """The record of the files the last good build of ``chapter`` wrote."""
    return Path(run_dir) / "status" / f"{chapter}.outputs.json"


def _own_files(run_dir: Path, chapter: str) -> list[str]:
    """The files of a chapter's last good build: its record, else (built before records) the files named after it."""
    try:
        listed = json.loads(outputs_record(run_dir, chapter).read_text())
        if isinstance(listed, list) and all(isinstance(p, str) for p in listed):
            return [p for p in listed if _inside(p)]
    except (OSError, ValueError):
        pass
    run_dir = Path(run_dir)
    named = [f"{chapter}.html", f"{chapter}.ipynb", f"metrics/{chapter}.json"]
    named += [p.relative_to(run_dir).as_posix() for p in sorted((run_dir / "tables").glob(f"{chapter}_*"))]
    return named


def _inside(relative: str) -> bool:
    parts = Path(relative).parts
    return bool(parts) and not Path(relative).is_absolute() and ".." not in parts and parts[0] not in (STALE, "status")


def record_outputs(run_dir: Path, chapter: str, placed: list[str]) -> None:
    """After a success: remove what the chapter's previous build wrote and this one did not, then list ``placed``."""
    run_dir = Path(run_dir)
    previous = set(_own_files(run_dir, chapter)) if outputs_record(run_dir, chapter).is_file() else set()
    for relative in sorted(previous - set(placed)):
        (run_dir / relative).unlink(missing_ok=True)
    shutil.rmtree(run_dir / STALE / chapter, ignore_errors=True)
    _remove_if_empty(run_dir / STALE)
    atomic_write_text(outputs_record(run_dir, chapter), canonical_json(sorted(placed)))


def withdraw(run_dir: Path, chapter: str) -> list[str]:
    """After a failure: move the chapter's last good outputs to ``stale/<chapter>/``; returns what was moved."""
    run_dir = Path(run_dir)
    moved = []
    for relative in _own_files(run_dir, chapter):
        source = run_dir / relative
        if not source.is_file():
            continue
        target = run_dir / STALE / chapter / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        source.replace(target)
        moved.append(relative)
    outputs_record(run_dir, chapter).unlink(missing_ok=True)
    return moved


def stale_page(run_dir: Path, chapter: str) -> Path | None:
    """The withdrawn page of a failed chapter, if its last good build left one."""
    page = Path(run_dir) / STALE / chapter / f"{chapter}.html"
    return page if page.is_file() else None


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:
        pass

