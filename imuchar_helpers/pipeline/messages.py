"""The build's one-line messages: a line to stderr, a failure described with its fix, its traceback in a log.

A chapter that fails, from any exception, prints one line naming the run, the chapter and the reason
(:func:`describe_failure`: the project's own message, or the exception's type, where it happened and what
to do), and writes the full traceback to its log (:func:`log_traceback`); the terminal never shows one.
"""

from __future__ import annotations

import errno
import os
import re
import sys
import tempfile
import traceback
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.pipeline.paths import display_path


def say(message: str) -> None:
    """One line to stderr in a single write, so parallel chapters (make -j) never interleave mid-line."""
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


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
    return _TYPE_FIXES.get(ename.rsplit(".", 1)[-1],
                           "if the inputs are valid this is a bug in imuchar: report it with the log")


def describe_failure(exc: BaseException, log: Path | None) -> str:
    """One line for a chapter's failure: the project's own message, or the exception's type and message, where, and
    the fix.
    """
    if isinstance(exc, ImucharError):
        return str(exc)
    if isinstance(exc, ChapterFailure):
        text = f"{exc.ename}: {exc.evalue} ({exc.where}); {fix_for(exc.ename, exc.evalue)}"
    else:
        named = isinstance(exc, OSError) and exc.filename and str(exc.filename) not in str(exc)
        place = f" ({exc.filename})" if named else ""
        err = exc.errno if isinstance(exc, OSError) else None
        text = f"{type(exc).__name__}: {exc}{place}; {fix_for(type(exc).__name__, str(exc), err)}"
    if log is not None:
        text += f"; the full traceback is in {display_path(log)}"
    return " ".join(text.split())


def log_traceback(log: Path, exc: BaseException) -> Path | None:
    """Append the full traceback to the chapter's log (or a temporary file when OUT cannot be written)."""
    text = getattr(exc, "tb", "") or "".join(traceback.format_exception(exc))
    for path in (log, None):
        try:
            if path is None:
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
