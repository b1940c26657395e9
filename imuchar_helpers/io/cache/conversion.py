"""Converting a recording into a cache entry: through a temporary folder, renamed into place in one step."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

from imuchar_helpers.errors import ImucharWarning
from imuchar_helpers.io import cache_store
from imuchar_helpers.io.cache.arrays import write_arrays
from imuchar_helpers.io.cache.chunked import convert_in_chunks
from imuchar_helpers.io.cache.keys import CACHE_VERSION, atomic_json, input_sha256
from imuchar_helpers.io.cache.notices import PROGRESS_AFTER_S, say
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.reading.source import check_unchanged
from imuchar_helpers.io.recording import read_recording

#: Text inputs up to this size are read whole by read_run; larger ones are converted in chunks.
IN_MEMORY_LIMIT_BYTES = 128 << 20


def convert(path: Path, layout: Layout, devices, folder: Path) -> None:
    """Write the cache of ``path`` into ``folder`` (through a temporary folder and one rename)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.{os.getpid()}.", dir=folder.parent))
    started = time.perf_counter()
    try:
        fill(path, layout, devices, folder, tmp)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        full = cache_store.disk_error(exc, folder.parent)
        if full is not None:
            raise full from None
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    release_freed_memory()
    seconds = time.perf_counter() - started
    if seconds > PROGRESS_AFTER_S:
        meta = json.loads((folder / "meta.json").read_text())
        say(f"cache  {path.name}: {meta['n_samples']:,} samples of {len(meta['columns'])} channels converted in "
             f"{seconds:.1f} s -> {folder}")


def fill(path: Path, layout: Layout, devices, folder: Path, tmp: Path) -> None:
    """Convert ``path`` into the temporary folder ``tmp`` and rename it to ``folder`` (the caller removes ``tmp``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        if streamable(path, layout):
            before = os.stat(path)
            n, columns, rate, rate_source, repairs = convert_in_chunks(path, layout, devices, tmp)
            check_unchanged(path, before)
            digest, time_source = input_sha256(path, folder.parent), "time column"
        else:
            data = read_recording(path, layout, devices=devices)
            write_arrays(data, tmp)
            n, columns, rate, rate_source, repairs = (len(data), list(data.channels.columns), data.sample_rate_hz,
                                                      data.rate_source, list(data.warnings))
            # Readers that do not hash what they parse (Parquet, ULog, LVM): the digest the entry is keyed on.
            digest, time_source = data.sha256 or input_sha256(path, folder.parent), data.time_source
    messages = [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]
    files = cache_store.durable_files(tmp)
    atomic_json(tmp / "meta.json", {"version": CACHE_VERSION, "source": str(path), "n_samples": int(n),
                                     "columns": [list(c) for c in columns], "sample_rate_hz": float(rate),
                                     "rate_source": rate_source, "repairs": list(repairs), "warnings": messages,
                                     "sha256": digest, "time_source": time_source, "files": files,
                                     "clocks": sorted(p.stem[len("clock_"):] for p in tmp.glob("clock_*.npy"))})
    cache_store.fsync_folder(tmp)
    try:
        os.replace(tmp, folder)
    except OSError:  # a complete cache is already there (written by another process): keep it
        shutil.rmtree(tmp, ignore_errors=True)
    cache_store.fsync_folder(folder.parent)


def release_freed_memory() -> None:
    """Give the conversion's freed buffers back to the operating system (glibc keeps them in its arenas).

    The launcher lives on while its kernel runs; without this it would hold the conversion's high-water
    mark of anonymous memory for the whole chapter.
    """
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass


def streamable(path: Path, layout: Layout) -> bool:
    """A plain (or gzipped) delimited text file too large to read whole."""
    if getattr(layout, "format", "csv") not in ("csv", None):
        return False
    return path.stat().st_size > IN_MEMORY_LIMIT_BYTES
