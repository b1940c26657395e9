"""Read a run once: a columnar cache of its converted samples, shared by every chapter.

The first chapter of a run converts the recording (whatever the layout reads)
into ``OUT/.cache/<key>/``; every later chapter, the launcher's input check and
the notebooks in JupyterLab open that instead of parsing the file again.

What is cached
--------------
``time.npy``
    The time base, s (float64, as :attr:`RunData.time_s`).
``channels.npy``
    The unit-converted channels, deg/s and m/s², one **row per channel**
    (shape ``(n_channels, n_samples)``, C order), so that each channel and
    each sensor's x/y/z triple is one contiguous slice.
``meta.json``
    The channel names (device, sensor, axis), the sampling rate and where it
    came from, and every warning the reader gave (repairs, repeated
    timestamps), re-issued on each load so a chapter reports the same as
    after a fresh read.

The key is the SHA-256 of the input's bytes, of the layout file's bytes, the
devices chosen, and the source of the ``io`` package (a change of the reader
invalidates every cache). Hashing a large input costs a pass over it, so the
digest is memoised beside the cache against the file's size and
modification time (``OUT/.cache/inputs/``); a changed file gets a new digest.

Why memory-mapped ``.npy`` and not Parquet
------------------------------------------
* **Bounded memory.** ``numpy.load(mmap_mode="r")`` maps the file: its pages
  are file-backed, shared between the chapters running at the same time, and
  dropped by the kernel under pressure; they are not anonymous memory. A
  Parquet file has to be decoded into anonymous buffers (pyarrow can map an
  uncompressed IPC file, but not a Parquet one), so a 24 h, 1 kHz, six-channel
  record would cost 4 GB per process before any analysis.
* **No copy into the analysis.** ``pandas.DataFrame(channels.T, copy=False)``
  wraps the mapped array as one block, and ``RunData.values(device, sensor)``
  is a view of three consecutive rows. Parquet columns would be copied into
  pandas (and consolidated) on every load.
* **Trivial, exact format.** Float64 bits are stored as read, so a record
  read from the cache is identical (not merely close) to one read from the
  CSV. The cost is size on disk (no compression: 8 bytes per value) and a
  format only numpy reads; the cache is a build artefact, not an export.

Atomicity, integrity and concurrency
------------------------------------
The cache is written into a temporary folder beside its final place (with
``write()``, each file ``fsync``'d) and renamed into place in one step, so a
reader (``make -j2`` runs chapters 01 and 02 of a run at once) sees either no
cache or a complete one, and a full disk fails the ``write()`` with one line
instead of a SIGBUS later. An exclusive ``flock`` on ``<key>.lock`` makes the
second chapter wait for the first one's conversion instead of converting
again. Every load checks the entry's files against the sizes and CRCs in its
``meta.json`` before mapping them; an entry that fails (edited, cut short,
damaged) is discarded and converted again from the recording, with one line
(never used, never a failure that sticks). Temporary folders of killed
writers and old entries are removed at the start of each build
(:mod:`imuchar_helpers.io.cache_store`: how, and the cost of the check).

A ROS 2 bag's folder is not cached (its reader reads it directly); its
digest is of every file inside it (:func:`tree_sha256`).

Large inputs
------------
A text file larger than ``IN_MEMORY_LIMIT_BYTES`` is converted in chunks
(pyarrow's streaming CSV reader, ``CHUNK_BYTES`` at a time) straight into the
cache files, with the same checks as :func:`imuchar_helpers.io.reading.read_run`
(finite values, time never going backwards, repeated timestamps counted); the
whole file never sits in memory. Smaller files, and every other format, go
through ``read_run`` itself.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import gzip
import hashlib
import io
import json
import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers import progress
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io import cache_store
from imuchar_helpers.io.cache_store import CacheCorrupt
from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.outputs import sha256_file
from imuchar_helpers.io.reading import RunData, sample_rate
from imuchar_helpers.io.recording import read_recording

#: Bump when the cache's content or layout changes (2: every entry lists its files' sizes and CRCs).
CACHE_VERSION = 2
#: Text inputs up to this size are read whole by read_run; larger ones are converted in chunks.
IN_MEMORY_LIMIT_BYTES = 128 << 20
#: Bytes of text per chunk of the streaming conversion.
CHUNK_BYTES = 16 << 20
#: Environment variable naming the cache folder (the build sets it to OUT/.cache for every chapter).
CACHE_ENV = "IMUCHAR_CACHE"
#: Conversions taking longer than this print one line (and a progress line every 10 s when chunked).
PROGRESS_AFTER_S = 2.0
_NPY_HEADER_BYTES = 128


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


def _say(message: str) -> None:
    """One line for the build's terminal: through the progress file inside a chapter's kernel, else stderr."""
    if os.environ.get(progress.PROGRESS_ENV):
        progress.say(message)
        return
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


def tree_sha256(folder: str | Path, *, file_digest=None) -> str:
    """SHA-256 over every file in ``folder`` (recursively, by relative path and content; a ROS 2 bag's folder).

    ``file_digest(path)`` gives a regular file's sha256 (default :func:`sha256_file`; the build passes its
    memoised one, so both give the same digest). A FIFO, a device or a socket inside is named with its type
    and never opened, so it cannot block.
    """
    folder = Path(folder)
    file_digest = file_digest or sha256_file
    digest = hashlib.sha256(b"tree\0")
    for base, dirs, files in os.walk(folder):
        dirs.sort()
        for name in sorted(files):
            path = Path(base) / name
            rel = path.relative_to(folder).as_posix()
            try:
                st = os.stat(path)
            except OSError as exc:
                digest.update(f"{rel}\0unreadable:{exc.errno}\n".encode())
                continue
            if not stat_is_regular(st.st_mode):
                digest.update(f"{rel}\0not-a-file:{st.st_mode & 0o170000}\n".encode())
                continue
            digest.update(f"{rel}\0{file_digest(path)}\n".encode())
    return digest.hexdigest()


def stat_is_regular(mode: int) -> bool:
    import stat

    return stat.S_ISREG(mode)


def input_sha256(path: str | Path, root: str | Path) -> str:
    """SHA-256 of ``path``'s bytes, memoised in ``root/inputs`` against its size and modification time."""
    path = Path(path)
    stat = path.stat()
    memo = Path(root) / "inputs" / (hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:32] + ".json")
    # ctime and inode too: a file replaced with the same size and mtime (cp -p, rsync, a restore) is hashed again.
    stamp = {"path": str(path.resolve()), "size": stat.st_size, "mtime_ns": stat.st_mtime_ns,
             "ctime_ns": stat.st_ctime_ns, "inode": stat.st_ino}
    try:
        known = json.loads(memo.read_text())
        if {k: known.get(k) for k in stamp} == stamp and isinstance(known.get("sha256"), str):
            return known["sha256"]
    except (OSError, ValueError):
        pass
    digest = sha256_file(path)
    _atomic_json(memo, stamp | {"sha256": digest})
    return digest


def _code_digest() -> str:
    digest = hashlib.sha256()
    for source in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    return digest.hexdigest()


def cache_key(path: str | Path, layout: Layout, devices, root: str | Path) -> str:
    """The cache key of ``path`` read through ``layout`` for ``devices`` (hex, 32 characters)."""
    chosen = list(devices) if devices is not None else list(layout.devices)
    parts = {"version": CACHE_VERSION, "input": input_sha256(path, root), "layout": sha256_file(layout.path),
             "devices": chosen, "code": _code_digest()}
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:32]


def _atomic_json(path: Path, value) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            json.dump(value, handle, sort_keys=True, indent=1)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def _locked(lock_path: Path):
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_run(path: str | Path, layout: Layout, *, devices=None, root: str | Path) -> RunData:
    """:func:`read_run` through the cache in ``root``: convert on first use, then memory-map.

    The returned :class:`RunData` holds read-only memory maps (``time_s`` and
    the channels' single block); the read warnings of the conversion are
    issued again as :class:`ImucharWarning`, as ``read_run`` issues them.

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
            with _locked(root / f"{key}.lock"):
                if not (folder / "meta.json").is_file():  # another chapter may have converted it meanwhile
                    cache_store.clean_temporaries(root)
                    _convert(path, layout, devices, folder)
        try:
            return load(folder, source=path)
        except CacheCorrupt as exc:
            if attempt == 2:
                raise ImucharError(f"{folder}: the read-once cache fails its check again right after it was written "
                                   f"({exc}); the disk may be failing: check it, or choose another OUT=") from None
            _say(f"warning: the cache of {path.name} ({folder}) failed its check ({exc}); "
                 "it is discarded and converted again from the recording")
            with _locked(root / f"{key}.lock"):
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
        return _mapped(folder, meta, source)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CacheCorrupt(f"cannot be mapped ({type(exc).__name__}: {exc})") from None


def _mapped(folder: Path, meta: dict, source) -> RunData:
    # Plain ndarray views of the maps (np.asarray drops the memmap subclass, keeps the mapping).
    time_s = np.asarray(np.load(folder / "time.npy", mmap_mode="r"))
    channels = np.asarray(np.load(folder / "channels.npy", mmap_mode="r"))
    columns = pd.MultiIndex.from_tuples([tuple(c) for c in meta["columns"]], names=["device", "sensor", "axis"])
    n = int(meta["n_samples"])
    if time_s.shape != (n,) or channels.shape != (len(columns), n):
        raise ValueError(f"arrays of shape {time_s.shape} and {channels.shape} for {n} samples of {len(columns)} channels")
    frame = pd.DataFrame(channels.T, columns=columns, copy=False)
    clocks = {name: np.asarray(np.load(folder / f"clock_{name}.npy", mmap_mode="r")) for name in meta.get("clocks", [])}
    for message in meta["warnings"]:
        warnings.warn(message, ImucharWarning, stacklevel=4)
    return RunData(source=Path(source), time_s=time_s, channels=frame, sample_rate_hz=float(meta["sample_rate_hz"]),
                   rate_source=meta["rate_source"], warnings=tuple(meta["repairs"]), sha256=meta.get("sha256"),
                   time_source=meta.get("time_source", "time column"), clocks=clocks)


def _convert(path: Path, layout: Layout, devices, folder: Path) -> None:
    """Write the cache of ``path`` into ``folder`` (through a temporary folder and one rename)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.{os.getpid()}.", dir=folder.parent))
    started = time.perf_counter()
    try:
        _fill(path, layout, devices, folder, tmp)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        full = cache_store.disk_error(exc, folder.parent)
        if full is not None:
            raise full from None
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _release_freed_memory()
    seconds = time.perf_counter() - started
    if seconds > PROGRESS_AFTER_S:
        meta = json.loads((folder / "meta.json").read_text())
        _say(f"cache  {path.name}: {meta['n_samples']:,} samples of {len(meta['columns'])} channels converted in "
             f"{seconds:.1f} s -> {folder}")


def _fill(path: Path, layout: Layout, devices, folder: Path, tmp: Path) -> None:
    """Convert ``path`` into the temporary folder ``tmp`` and rename it to ``folder`` (the caller removes ``tmp``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        if _streamable(path, layout):
            before = os.stat(path)
            n, columns, rate, rate_source, repairs = _convert_in_chunks(path, layout, devices, tmp)
            after = os.stat(path)
            if (before.st_ino, before.st_size, before.st_mtime_ns) != (after.st_ino, after.st_size, after.st_mtime_ns):
                raise ImucharError(f"{path}: the file changed while it was being read (it is still being written or "
                                   "copied); wait until it is complete and build again")
            digest, time_source = input_sha256(path, folder.parent), "time column"
        else:
            data = read_recording(path, layout, devices=devices)
            _write_arrays(data, tmp)
            n, columns, rate, rate_source, repairs = (len(data), list(data.channels.columns), data.sample_rate_hz,
                                                      data.rate_source, list(data.warnings))
            # Readers that do not hash what they parse (Parquet, ULog, LVM): the digest the entry is keyed on.
            digest, time_source = data.sha256 or input_sha256(path, folder.parent), data.time_source
    messages = [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]
    files = cache_store.durable_files(tmp)
    _atomic_json(tmp / "meta.json", {"version": CACHE_VERSION, "source": str(path), "n_samples": int(n),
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


def _release_freed_memory() -> None:
    """Give the conversion's freed buffers back to the operating system (glibc keeps them in its arenas).

    The launcher lives on while its kernel runs; without this it would hold the conversion's high-water
    mark of anonymous memory for the whole chapter.
    """
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass


def _write_arrays(data: RunData, folder: Path) -> None:
    """The arrays as ``.npy`` files, written with ``write()`` (never through a memory map: a full disk raises here)."""
    np.save(folder / "time.npy", np.ascontiguousarray(data.time_s, dtype=np.float64))
    for name, clock in data.clocks.items():
        np.save(folder / f"clock_{name}.npy", np.ascontiguousarray(clock, dtype=np.float64))
    with open(folder / "channels.npy", "wb") as handle:
        handle.write(_npy_header({"descr": "<f8", "fortran_order": False, "shape": (data.channels.shape[1], len(data))}))
        for column in data.channels.columns:  # one row per channel, one channel in memory at a time
            handle.write(np.ascontiguousarray(data.channels[column].to_numpy(dtype=np.float64), dtype="<f8").data)


def _streamable(path: Path, layout: Layout) -> bool:
    """A plain (or gzipped) delimited text file too large to read whole."""
    if getattr(layout, "format", "csv") not in ("csv", None):
        return False
    return path.stat().st_size > IN_MEMORY_LIMIT_BYTES


# --------------------------------------------------------------------------- chunked conversion


class _GrowingNpy:
    """A 1-D float64 ``.npy`` written in appended chunks, its header fixed up at the end."""

    def __init__(self, path: Path):
        self.path = path
        self.handle = open(path, "wb")
        self.handle.write(b"\0" * _NPY_HEADER_BYTES)
        self.count = 0

    def append(self, values: np.ndarray) -> None:
        self.handle.write(np.ascontiguousarray(values, dtype="<f8").tobytes())
        self.count += values.size

    def close(self) -> None:
        self.handle.seek(0)
        self.handle.write(_npy_header({"descr": "<f8", "fortran_order": False, "shape": (self.count,)}))
        self.handle.close()


def _npy_header(header: dict) -> bytes:
    text = repr(header).encode("latin1")
    pad = _NPY_HEADER_BYTES - 10 - len(text) - 1
    if pad < 0:
        raise ImucharError("cache: array header too long")  # pragma: no cover - shapes are short
    return b"\x93NUMPY\x01\x00" + (_NPY_HEADER_BYTES - 10).to_bytes(2, "little") + text + b" " * pad + b"\n"


def _last_line_start(path: Path) -> int:
    """Offset in the (decompressed) text where its last line starts."""
    last_end = previous_end = 0  # offsets just after the last two newlines seen
    position = 0
    with (gzip.open(path, "rb") if path.suffix == ".gz" else path.open("rb")) as handle:
        while chunk := handle.read(16 << 20):
            i = chunk.rfind(b"\n")
            if i >= 0:
                j = chunk.rfind(b"\n", 0, i)
                previous_end = position + j + 1 if j >= 0 else last_end
                last_end = position + i + 1
            position += len(chunk)
    # a final newline ends the last line; it starts after the newline before it
    return previous_end if last_end == position else last_end


class _Head(io.RawIOBase):
    """The first ``limit`` bytes of a (decompressed) file, as a readable stream."""

    def __init__(self, path: Path, limit: int):
        self.handle = gzip.open(path, "rb") if path.suffix == ".gz" else path.open("rb")
        self.left = limit

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        if self.left <= 0:
            return 0
        data = self.handle.read(min(len(buffer), self.left))
        buffer[: len(data)] = data
        self.left -= len(data)
        return len(data)

    def close(self) -> None:
        self.handle.close()
        super().close()


def _convert_in_chunks(path: Path, layout: Layout, devices, folder: Path, limit: int | None = None):
    """Stream a large CSV into ``folder`` with read_run's checks; returns (n, columns, rate, rate_source, repairs)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from imuchar_helpers.io import reading, validation

    chosen = devices if devices is not None else tuple(layout.devices)
    for device in chosen:
        if device not in layout.devices:
            raise ImucharError(f"{path}: device '{device}' is not in the layout {layout.path.name}; its devices are {', '.join(layout.devices)}")
    skipped, header, n_columns = reading._preamble(path, layout)
    used: dict[int, str] = {}
    time_index = None
    if layout.time_column is not None:
        time_index = reading._column_index(layout.time_column, header, n_columns, path=path, layout=layout, what="time")
        used[time_index] = "time"
    wanted = []
    for device in chosen:
        for sensor, spec in layout.devices[device].items():
            for axis, column in zip(spec.axes, spec.columns):
                what = f"{device} {sensor} {axis}"
                index = reading._column_index(column, header, n_columns, path=path, layout=layout, what=what)
                if index in used:
                    raise validation.mapped_twice(layout.path, f"column {index + 1}{reading._named(header, index)}", used[index], what)
                used[index] = what
                wanted.append((device, sensor, axis, index, spec.to_si, spec.unit))
    first_data_line = skipped + (1 if layout.header else 0) + 1
    read_options = pacsv.ReadOptions(skip_rows=skipped + (1 if layout.header else 0),
                                     column_names=[f"c{i}" for i in range(n_columns)], block_size=CHUNK_BYTES)
    convert_options = pacsv.ConvertOptions(include_columns=[f"c{i}" for i in sorted(used)],
                                           column_types={f"c{i}": pa.float64() for i in used})
    parse_options = pacsv.ParseOptions(delimiter=layout.delimiter)

    time_file = _GrowingNpy(folder / "time.npy")
    channel_files = [_GrowingNpy(folder / f".channel{i}.raw") for i in range(len(wanted))]
    n = 0
    truncated = False
    first_t = last_t = None
    repeated, first_repeat = 0, None
    next_report = time.perf_counter() + 10.0
    try:
        source = path if limit is None else pa.PythonFile(_Head(path, limit), mode="r")
        # The system allocator, not arrow's pooled one: each chunk's buffers go back to the operating system when
        # it is written, so the launcher does not keep the conversion's high-water mark for the rest of its life.
        reader = pacsv.open_csv(source, read_options=read_options, parse_options=parse_options,
                                convert_options=convert_options, memory_pool=pa.system_memory_pool())
        for batch in reader:
            line0 = first_data_line + n
            for (device, sensor, axis, index, to_si, unit), out in zip(wanted, channel_files):
                raw = reading._column(batch, index, path, line0, used[index])
                values = raw * to_si
                reading._check_scaled(values, raw, path, line0, index, used[index], sensor, unit)
                out.append(values)
            if time_index is not None:
                t = reading._column(batch, time_index, path, line0, "time") * layout.time_unit_to_s
                joined = t if last_t is None else np.concatenate([[last_t], t])
                offset = line0 if last_t is None else line0 - 1
                steps = np.diff(joined)
                if (steps < 0).any():
                    first = int(np.argmax(steps < 0)) + 1
                    raise ImucharError(
                        f"{path} line {offset + first}, column {time_index + 1} (time): time goes backwards "
                        f"({joined[first - 1]:.6g} s then {joined[first]:.6g} s); sort the rows by time or split the file into runs")
                zero = steps == 0
                if zero.any():
                    if first_repeat is None:
                        first_repeat = offset + int(np.argmax(zero)) + 1
                    repeated += int(zero.sum())
                if first_t is None and t.size:
                    first_t = float(t[0])
                if t.size:
                    last_t = float(t[-1])
                time_file.append(t)
            n += batch.num_rows
            if time.perf_counter() > next_report:
                _say(f"cache  {path.name}: {n:,} rows converted ...")
                next_report = time.perf_counter() + 10.0
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        message, drop_line = reading._diagnose(path, layout, skipped, used, n_columns)
        if drop_line is None or limit is not None:
            raise ImucharError(message) from None
        truncated = True
    finally:
        time_file.close()
        for out in channel_files:
            out.close()
    if truncated:
        # The one repair read_run makes: a truncated last line (a recording cut off mid-write) is dropped.
        for out in channel_files:
            out.path.unlink(missing_ok=True)
        result = _convert_in_chunks(path, layout, devices, folder, limit=_last_line_start(path))
        repair = f"{path} line {drop_line}: truncated last line dropped (it had fewer columns than the rest)"
        warnings.warn(repair, ImucharWarning, stacklevel=2)
        return result[:4] + ([repair] + list(result[4]),)
    if n == 0:
        raise ImucharError(f"{path}: the file has a header but no data rows; record data or point the manifest at the right file")
    if time_index is None:
        t = np.arange(n) / layout.sample_rate_hz
        np.save(folder / "time.npy", t)
        first_t, last_t = float(t[0]), float(t[-1])
    rate, rate_source = sample_rate(layout, n, first_t, last_t, source=path)
    # The same checks as every reader's (validation.check_time), on the memory-mapped time base; repeated stamps among them.
    repairs = validation.check_time(path, layout, np.load(folder / "time.npy", mmap_mode="r"), rate_hz=rate, rate_source=rate_source,
                                    stamped=time_index is not None, unit=layout.time_unit,
                                    locate=lambda row: f"line {first_data_line + row}")
    for message in repairs:
        warnings.warn(message, ImucharWarning, stacklevel=2)
    # The channels side by side, one row each: the header, then each channel's raw bytes in turn.
    with open(folder / "channels.npy", "wb") as handle:
        handle.write(_npy_header({"descr": "<f8", "fortran_order": False, "shape": (len(wanted), n)}))
        for out in channel_files:
            with open(out.path, "rb") as part:
                part.seek(_NPY_HEADER_BYTES)
                shutil.copyfileobj(part, handle, 16 << 20)
            out.path.unlink()
    columns = [(device, sensor, axis) for device, sensor, axis, *_ in wanted]
    return n, columns, rate, rate_source, repairs
