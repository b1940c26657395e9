"""A run through the cache: converted on first use (one chapter at a time, under a lock), then memory-mapped."""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import os
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io import cache_store
from imuchar_helpers.io.cache.conversion import convert
from imuchar_helpers.io.cache.keys import CACHE_VERSION, cache_key, tree_sha256
from imuchar_helpers.io.cache.notices import say
from imuchar_helpers.io.cache_store import CacheCorrupt
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.recording import read_recording

#: Environment variable naming the cache folder (the build sets it to OUT/.cache for every chapter).
CACHE_ENV = "IMUCHAR_CACHE"


def default_root(out_dir: str | Path) -> Path:
    """The cache folder for a chapter writing to ``out_dir``: ``$IMUCHAR_CACHE``, else ``OUT/.cache``.

    ``out_dir`` is a run's report folder (``OUT/<run>``) or a build's staging
    folder inside it (``OUT/<run>/.staging/<chapter>``).
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    path = Path(out_dir).resolve()
    if ".staging" in path.parts:
        path = Path(*path.parts[: path.parts.index(".staging")])
    return path.parent / ".cache"


@contextlib.contextmanager
def locked(lock_path: Path):
    """Hold an exclusive ``flock`` on ``lock_path`` (created if missing) while the block runs."""
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_run(path: str | Path, layout: Layout, *, devices=None, root: str | Path, check: bool = True) -> RunData:
    """:func:`read_run` through the cache in ``root``: convert on first use, then memory-map.

    The returned :class:`RunData` holds read-only memory maps (``time_s`` and
    the channels' single block); the read warnings of the conversion are
    issued again as :class:`ImucharWarning`, as ``read_run`` issues them.
    ``check=False`` skips the CRC pass over the entry's arrays (:func:`load`), for a caller that only needs the
    entry to exist (the build's check before a chapter's kernel, which checks it again).

    Raises
    ------
    ImucharError
        Whatever ``read_run`` raises for the input (nothing is cached then).
    """
    path = Path(path)
    if path.is_dir():  # a ROS 2 bag's folder: read directly, its digest over every file inside
        digest = tree_sha256(path)
        data = read_recording(path, layout, devices=devices)
        return data if data.sha256 else dataclasses.replace(data, sha256=digest)
    if not path.is_file():  # a missing file (or a FIFO, a device): the reader's one-line error
        return read_recording(path, layout, devices=devices)
    root = Path(root)
    key = cache_key(path, layout, devices, root)
    folder = root / key
    for attempt in (1, 2):
        if not (folder / "meta.json").is_file():
            with locked(root / f"{key}.lock"):
                if not (folder / "meta.json").is_file():  # another chapter may have converted it meanwhile
                    cache_store.clean_temporaries(root)
                    convert(path, layout, devices, folder)
        try:
            return load(folder, source=path, check=check)
        except CacheCorrupt as exc:
            if attempt == 2:
                raise ImucharError(f"{folder}: the read-once cache fails its check again right after it was written "
                                   f"({exc}); the disk may be failing: check it, or choose another OUT=") from None
            say(f"warning: the cache of {path.name} ({folder}) failed its check ({exc}); "
                 "it is discarded and converted again from the recording")
            with locked(root / f"{key}.lock"):
                try:
                    cache_store.verify(folder, cache_store.read_meta(folder))
                except CacheCorrupt:  # (another chapter may have converted it again meanwhile)
                    cache_store.discard(folder)
    raise AssertionError("unreachable")  # pragma: no cover


def load(folder: str | Path, *, source: str | Path, check: bool = True) -> RunData:
    """A cache folder as :class:`RunData` (memory-mapped), re-issuing its read warnings.

    Raises
    ------
    CacheCorrupt
        With ``check``, when a file of the entry does not match the size and CRC its ``meta.json`` lists
        (before anything is mapped), or cannot be mapped.
    """
    folder = Path(folder)
    meta = cache_store.read_meta(folder)
    if check:
        if meta.get("version") != CACHE_VERSION:
            raise CacheCorrupt(f"written by cache version {meta.get('version')}, {CACHE_VERSION} expected")
        cache_store.verify(folder, meta)
        cache_store.touch_used(folder)
    try:
        return mapped(folder, meta, source)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CacheCorrupt(f"cannot be mapped ({type(exc).__name__}: {exc})") from None


def mapped(folder: Path, meta: dict, source) -> RunData:
    """The entry's arrays memory-mapped into a :class:`RunData`, its read warnings issued again."""
    # Plain ndarray views of the maps (np.asarray drops the memmap subclass, keeps the mapping).
    time_s = np.asarray(np.load(folder / "time.npy", mmap_mode="r"))
    channels = np.asarray(np.load(folder / "channels.npy", mmap_mode="r"))
    columns = pd.MultiIndex.from_tuples([tuple(c) for c in meta["columns"]], names=["device", "sensor", "axis"])
    n = int(meta["n_samples"])
    if time_s.shape != (n,) or channels.shape != (len(columns), n):
        raise ValueError(f"arrays of shape {time_s.shape} and {channels.shape} for {n} samples of {len(columns)} "
                         "channels")
    frame = pd.DataFrame(channels.T, columns=columns, copy=False)
    clocks = {name: np.asarray(np.load(folder / f"clock_{name}.npy", mmap_mode="r")) for name in meta.get("clocks", [])}
    for message in meta["warnings"]:
        warnings.warn(message, ImucharWarning, stacklevel=4)
    return RunData(source=Path(source), time_s=time_s, channels=frame, sample_rate_hz=float(meta["sample_rate_hz"]),
                   rate_source=meta["rate_source"], warnings=tuple(meta["repairs"]), sha256=meta.get("sha256"),
                   time_source=meta.get("time_source", "time column"), clocks=clocks)
