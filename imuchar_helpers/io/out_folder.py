"""The report folder OUT: which folders a build may write, and which ``make clean`` may delete.

A build writes only into a folder that is not the project, one of its parents, HOME or one
of its parents, and that is empty, new or already a report folder. The first build marks
the folder as its own with :data:`MARKER`; ``make clean`` deletes a folder only when it
carries that mark (or the ``.build/plan.mk`` that every earlier build left), so no value of
OUT, however it is spelled (absolute, relative, through a link, ``$HOME``), deletes a folder
the build did not make.

Standard library only: ``make clean`` runs without the project's environment.

``python -m imuchar_helpers.io.out_folder clean``  deletes $IMUCHAR_OUT when it is marked
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from imuchar_helpers.errors import ImucharError

#: The project's root: the folder holding the package.
PROJECT_ROOT = Path(__file__).resolve().parents[2]
#: The file a build leaves in OUT to mark it as a report folder of its own.
MARKER = ".imuchar-report"
#: What builds before the marker left in every report folder (still accepted as a mark).
LEGACY_MARK = Path(".build") / "plan.mk"


def _protected() -> list[Path]:
    """Folders that are never a report folder: the project root and HOME, with all their parents."""
    protected: list[Path] = []
    for anchor in (PROJECT_ROOT, Path.home()):
        resolved = anchor.resolve()
        protected += [resolved, *resolved.parents]
    return protected


def is_marked(folder: Path) -> bool:
    """True when ``folder`` was made by a build (it holds the marker, or an earlier build's plan)."""
    folder = Path(folder)
    return (folder / MARKER).is_file() or (folder / LEGACY_MARK).is_file()


def _refuse_protected(text: str) -> Path:
    """``text`` resolved, or one line when it is the project, HOME or a parent of either."""
    if text.strip().startswith("~"):
        raise ImucharError(f"OUT={text} starts with ~, which the build does not expand; give the folder's own path, "
                           "e.g. OUT=reports")
    resolved = Path(text).resolve()
    if resolved in _protected():
        raise ImucharError(f"OUT={text} is {resolved}, the project, HOME or a parent of them; "
                           "give the report folder its own folder, e.g. OUT=reports")
    return resolved


def check_out(out_root: str | Path | None) -> Path:
    """The report folder, or one line when it is empty or unusable.

    Refused: an empty name, a line break or NUL, a name starting with ``~``, the project
    root, HOME or a parent of either (``/`` included), and a file.
    """
    text = "" if out_root is None else str(out_root)
    if not text.strip():
        raise ImucharError("OUT is empty; give the report folder, e.g. make report OUT=reports")
    if "\n" in text or "\0" in text:
        raise ImucharError(f"OUT {text!r} holds a line break or NUL; choose a plain folder name")
    path = Path(text)
    _refuse_protected(text)
    if path.exists() and not path.is_dir():
        raise ImucharError(f"OUT={text} is a file, not a folder; choose another OUT=")
    return path


def mark_out(out_root: Path) -> Path:
    """Create OUT if needed and mark it as a report folder (idempotent).

    An existing folder with files in it that no build marked is refused with one line: once
    marked, ``make clean`` would delete it, and ``OUT=data`` would mix the report into data.
    """
    out_root = Path(out_root)
    if out_root.is_dir() and not is_marked(out_root) and any(out_root.iterdir()):
        raise ImucharError(f"OUT={out_root} ({out_root.resolve()}) holds files that no build made; "
                           "choose a new or empty folder, e.g. OUT=reports")
    out_root.mkdir(parents=True, exist_ok=True)
    marker = out_root / MARKER
    if not marker.is_file():
        marker.write_text("A report folder made by imuchar's make report; make clean deletes this folder.\n")
    return marker


def clean(out_root: str | Path | None) -> str:
    """Delete the report folder OUT when a build made it; one line saying what happened.

    Refused with one line, deleting nothing: everything :func:`check_out` refuses, a link
    (its target is not removed through it), and a folder without the build's mark.
    """
    text = "" if out_root is None else str(out_root)
    path = Path(text)
    if text.strip() and "\0" not in text and "\n" not in text:
        _refuse_protected(text)
        if path.is_symlink():
            raise ImucharError(f"OUT={text} is a link to {path.resolve()}; give the report folder itself, not a link")
    if text.strip() and path.is_dir() and not is_marked(path):
        raise ImucharError(f"make clean: OUT={text} ({path.resolve()}) was not made by make report "
                           f"(it has no {MARKER}); nothing deleted, remove it by hand if you mean to")
    path = check_out(text)
    if not path.exists():
        return f"clean  {text}: nothing to remove"
    shutil.rmtree(path)
    return f"clean  removed {text}"


def main(argv: list[str] | None = None) -> int:
    """``python -m imuchar_helpers.io.out_folder clean``: remove OUT (``$IMUCHAR_OUT``); the exit status."""
    argv = sys.argv[1:] if argv is None else argv
    if argv != ["clean"]:
        print("usage: python -m imuchar_helpers.io.out_folder clean   (OUT from $IMUCHAR_OUT)", file=sys.stderr)
        return 2
    try:
        print(clean(os.environ.get("IMUCHAR_OUT", "reports")), flush=True)
    except ImucharError as exc:
        print(f"error: {exc}", flush=True)
        return 2
    except OSError as exc:
        print(f"error: make clean: {exc.strerror or exc} ({exc.filename}); nothing more deleted", flush=True)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
