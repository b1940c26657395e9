"""Where the build's things live: the project's notebooks and helpers, the build's folder inside OUT and its stamps.

Every module of the build names its files through these functions, so ``OUT/.build`` has one layout::

    OUT/.build/
      plan.mk, context.json, digests.json, index.sha256, lock
      inputs/<run>/<chapter>.sha256   the chapter's input digest (written only when it changes)
      done/<run>/<chapter>.ok         the chapter's target (holds the input digest it was built from)
      logs/<run>/<chapter>.log        the kernel's output and a failure's traceback
      inconsistent/<run>              a run whose input changed between its chapters
"""

from __future__ import annotations

import os
from pathlib import Path

from imuchar_helpers.io.outputs import atomic_write_text

PROJECT_ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = PROJECT_ROOT / "notebooks"
TEMPLATES = Path(__file__).with_name("templates")
PACKAGE = Path(__file__).resolve().parents[1]
#: The helper files every chapter depends on: the whole package, every layer and subpackage.
HELPER_SUFFIXES = (".py", ".toml", ".j2", ".json")
#: The build's own folder inside OUT (the plan, stamps, logs, the lock).
BUILD_DIR = ".build"


def helper_sources() -> list[Path]:
    """Every source and data file of the package, recursively (so a new subpackage is tracked too)."""
    return sorted(p for p in PACKAGE.rglob("*")
                  if p.is_file() and p.suffix in HELPER_SUFFIXES and "__pycache__" not in p.parts)


def display_path(path: Path) -> str:
    """A path relative to the working folder when inside it (so reports do not depend on where a clone lives)."""
    path = Path(os.path.abspath(path))  # not resolve(): a symbolic link (or a loop of them) is shown as named
    try:
        return path.relative_to(os.path.abspath(Path.cwd())).as_posix()
    except ValueError:
        return path.as_posix()


def build_dir(out_root: Path) -> Path:
    """The build's own folder, ``OUT/.build``."""
    return Path(out_root) / BUILD_DIR


def inputs_stamp(out_root: Path, run_id: str, chapter: str) -> Path:
    """The stamp of the inputs of ``run_id``'s ``chapter`` (their digests)."""
    return build_dir(out_root) / "inputs" / run_id / f"{chapter}.sha256"


def done_stamp(out_root: Path, run_id: str, chapter: str) -> Path:
    """The stamp of a successful build of ``run_id``'s ``chapter``."""
    return build_dir(out_root) / "done" / run_id / f"{chapter}.ok"


def log_path(out_root: Path, run_id: str, chapter: str) -> Path:
    """The execution log of ``run_id``'s ``chapter``."""
    return build_dir(out_root) / "logs" / run_id / f"{chapter}.log"


def write_text_if_changed(path: Path, text: str) -> None:
    """Write ``text`` atomically unless ``path`` already holds it, so make sees a stamp change only when it changed."""
    try:
        if path.read_text() == text:
            return
    except (OSError, UnicodeDecodeError):
        pass
    atomic_write_text(path, text)
