"""Writing a chapter's outputs: atomically, deterministically.

Every file is written to a temporary name in its own folder and then renamed
into place, so a build killed midway never leaves a half-written file that
looks finished. JSON is canonical (sorted keys, fixed indentation, no NaN) and
CSV floats use a fixed format, so two builds of the same inputs are
byte-identical.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from imuchar_helpers.metrics import FORMAT_VERSION, check_written

CSV_FLOAT_FORMAT = "%.10g"
_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; reports are ordinary readable files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` as UTF-8, atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars and arrays to Python, NaN and inf to None, dataclasses via to_dict()."""
    if hasattr(value, "to_dict") and not isinstance(value, (pd.DataFrame, pd.Series)):
        return jsonable(value.to_dict())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return value.as_posix()
    return value


def canonical_json(value: Any) -> str:
    """``value`` as canonical JSON: indented, keys sorted, no NaN, a final newline."""
    return json.dumps(jsonable(value), indent=2, sort_keys=True, allow_nan=False, ensure_ascii=False) + "\n"


def write_json(path: str | Path, document: Any, *, check: Callable[..., None]) -> Path:
    """Write ``document`` as canonical JSON, atomically, once its contract accepts it.

    Parameters
    ----------
    path : path
        The file to write.
    document : object
        Anything :func:`jsonable` turns into plain JSON.
    check : callable
        ``check(plain, where=str(path))``: the contract's check of the plain document, raising one ImucharError
        line naming the file, the key and the fix (e.g. :func:`imuchar_helpers.metrics.check_written`). Nothing
        is written when it raises.
    """
    plain = jsonable(document)
    check(plain, where=str(path))
    return atomic_write_text(path, canonical_json(plain))


def deep_merge(base: dict, extra: Mapping) -> dict:
    """Merge ``extra`` into ``base`` recursively (``extra`` wins on conflicts); returns ``base``."""
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            deep_merge(base[key], value)
        else:
            base[key] = jsonable(value)
    return base


class ChapterOutputs:
    """The files one chapter writes into its output folder.

    Parameters
    ----------
    out_dir : path
        The folder of the run's report (the build passes a staging folder and
        moves its contents into ``reports/<run id>/`` when the chapter succeeds).
    chapter : str
        The chapter's notebook name, e.g. ``"01_static_bias"``.
    """

    def __init__(self, out_dir: str | Path, chapter: str):
        self.out_dir = Path(out_dir)
        self.chapter = chapter
        self._metrics: dict = {"format_version": FORMAT_VERSION}

    @property
    def metrics_path(self) -> Path:
        """The chapter's metrics file, ``<out_dir>/metrics/<chapter>.json``."""
        return self.out_dir / "metrics" / f"{self.chapter}.json"

    def metrics(self, entries: Mapping) -> None:
        """Add ``entries`` to this chapter's metrics (deep-merged) and write them, stamped with the format version.

        The keys and their shapes are the metrics contract (:mod:`imuchar_helpers.metrics`): what it does not
        allow raises one ImucharError line naming the file and the key, and neither the file nor this
        chapter's metrics change.
        """
        merged = deep_merge(copy.deepcopy(self._metrics), entries)
        write_json(self.metrics_path, merged, check=partial(check_written, partial=True))
        self._metrics = merged

    def checked_json(self, relative: str, document: Any, *, check: Callable[..., None]) -> Path:
        """Write a document of its own contract (``fleet.json``, ...) at ``<out_dir>/<relative>``, checked by
        ``check`` (see :func:`write_json`).
        """
        return write_json(self.out_dir / relative, document, check=check)

    def table(self, name: str, frame: pd.DataFrame) -> Path:
        """Write a table as ``tables/<chapter>_<name>.csv`` with fixed float formatting."""
        path = self.out_dir / "tables" / f"{self.chapter}_{name}.csv"
        return atomic_write_text(path, frame.to_csv(float_format=CSV_FLOAT_FORMAT, lineterminator="\n"))

    def text(self, relative: str, content: str) -> Path:
        """Write an export (a Kalibr yaml, a MATLAB script, ...) at ``<out_dir>/<relative>``."""
        return atomic_write_text(self.out_dir / relative, content)


def sha256_file(path: str | Path, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 of a file (read only)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        while block := handle.read(chunk):
            digest.update(block)
    return digest.hexdigest()
