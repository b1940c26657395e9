"""The read-once cache's storage: entries that prove their bytes, durable writes, leftovers and eviction.

:mod:`imuchar_helpers.io.cache` decides *what* is cached; this module keeps
each entry honest on disk.

Proof of the bytes
------------------
Every file of an entry (``time.npy``, ``channels.npy``, ``clock_*.npy``) is
listed in its ``meta.json`` with its size and a CRC-32 of its whole content
(zlib's, chained over 4 MiB blocks). :func:`verify` reads each file with
``read()`` (never through a memory map, so a file cut short is an error, not
a SIGBUS) and compares both before the arrays are mapped. The CRC detects
any change of up to 32 consecutive bits and every other corruption with a
probability of 1 − 2⁻³²; it is a check against damage (a flipped sector, a
cut copy, an edited file), not against someone forging an entry on purpose.
Verifying a 10⁷-sample, six-channel record (560 MB of arrays) costs one
read pass: about 1 s on the 2-core build machine (see
``tests/io/test_cache_integrity.py``, which measures it), and the pass leaves
the pages in the page cache that the analysis reads next.

Durable writes
--------------
Arrays are written with ``write()`` into a temporary folder
``.<key>.<pid>.<random>`` beside the entry, each file is ``fsync``'d, then the
folder is renamed into place and its parent ``fsync``'d: a full disk
(ENOSPC) raises at the ``write()`` that did not fit, never later as a SIGBUS
through a memory map, and no partial entry is ever under the entry's name.

Leftovers and eviction
----------------------
A build killed while it converts leaves its temporary folder; :func:`clean`
removes every temporary folder whose writer (the pid in its name) is gone,
and evicts entries not used for ``CACHE_MAX_DAYS`` days (default 30), then the
least recently used ones while the cache is over ``CACHE_MAX_GB`` gigabytes
(default 20; an entry used in the last hour is kept). ``make report`` runs it
at the start of every build (``make report CACHE_MAX_GB=5 CACHE_MAX_DAYS=7``).
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from imuchar_helpers.errors import ImucharError

#: The make variables (through the environment) that bound the cache, and their defaults.
MAX_GB_ENV = "IMUCHAR_CACHE_MAX_GB"
MAX_DAYS_ENV = "IMUCHAR_CACHE_MAX_DAYS"
DEFAULT_MAX_GB = 20.0
DEFAULT_MAX_DAYS = 30.0
#: An entry used more recently than this is never evicted for size (a build running now may need it), s.
KEEP_RECENT_S = 3600.0
#: The file touched on every load, so its mtime is the entry's last use.
USED = ".used"
_BLOCK = 4 << 20
_TEMP = re.compile(r"^\.(?P<key>[0-9a-f]{32})\.(?:(?P<pid>\d+)\.)?[A-Za-z0-9_]+$")


class CacheCorrupt(Exception):
    """An entry whose files do not match what its ``meta.json`` says (the reason as the message)."""


def file_check(path: Path) -> dict:
    """``{"size": bytes, "crc32": "8 hex digits"}`` of ``path``, read with ``read()`` in blocks."""
    crc, size = 0, 0
    with open(path, "rb") as handle:
        while block := handle.read(_BLOCK):
            crc = zlib.crc32(block, crc)
            size += len(block)
    return {"size": size, "crc32": f"{crc:08x}"}


def verify(folder: Path, meta: dict) -> None:
    """Check every array file of the entry in ``folder`` against ``meta["files"]``.

    Raises
    ------
    CacheCorrupt
        A file is missing, of another size, or its CRC differs; or the entry lists no files (written by an older
        version).
    """
    files = meta.get("files")
    if not isinstance(files, dict) or not files:
        raise CacheCorrupt("it lists no checksums")
    for name, expected in sorted(files.items()):
        path = folder / name
        try:
            size = path.stat().st_size
        except OSError as exc:
            raise CacheCorrupt(f"{name} cannot be opened ({exc.strerror})") from None
        if size != expected.get("size"):
            raise CacheCorrupt(f"{name} has {size:,} bytes, {expected.get('size'):,} expected (cut short or replaced)")
        try:
            found = file_check(path)
        except OSError as exc:
            raise CacheCorrupt(f"{name} cannot be read ({exc.strerror})") from None
        if found != expected:
            raise CacheCorrupt(f"{name}: its bytes changed since it was written (CRC {found['crc32']}, "
                               f"{expected.get('crc32')} expected)")


def durable_files(folder: Path) -> dict:
    """Fsync every array file in ``folder`` and return their checks for ``meta.json``."""
    checks = {}
    for path in sorted(folder.glob("*.npy")):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        checks[path.name] = file_check(path)
    return checks


def fsync_folder(folder: Path) -> None:
    """Flush ``folder``'s entries to disk (a rename inside it is then durable); nothing where it cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def disk_error(exc: OSError, root: Path, needed: int | None = None) -> ImucharError | None:
    """One line for a full disk or quota while writing the cache in ``root`` (None for other errors)."""
    if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
        return None
    size = f" ({needed / 1e6:,.0f} MB needed)" if needed else ""
    what = "full" if exc.errno == errno.ENOSPC else "over its quota"
    return ImucharError(f"{root}: the disk holding the read-once cache is {what}{size}; nothing was cached. "
                        "Free some space, lower CACHE_MAX_GB= or choose another OUT=")


def touch_used(folder: Path) -> None:
    """Mark a cache entry as used now (its marker file's mtime); nothing on a read-only cache."""
    try:
        (folder / USED).touch()
    except OSError:
        pass  # a read-only cache still reads


def discard(folder: Path) -> None:
    """Remove an entry: renamed out of its place first (one step), then deleted."""
    if not folder.exists():
        return
    trash = folder.with_name(f".{folder.name}.{os.getpid()}.discard{time.monotonic_ns()}")
    try:
        os.replace(folder, trash)
    except OSError:
        trash = folder
    shutil.rmtree(trash, ignore_errors=True)


def process_alive(pid: int) -> bool:
    """True while process ``pid`` runs (a zombie counts as gone):
    the one check behind every stale-lock and leftover test.
    """
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def clean_temporaries(root: Path) -> list[Path]:
    """Remove the temporary folders in ``root`` whose writer is gone (pid dead, or no pid and over an hour old)."""
    removed = []
    try:
        names = os.listdir(root)
    except OSError:
        return removed
    for name in names:
        match = _TEMP.match(name)
        if not match:
            continue
        path = Path(root) / name
        pid = match.group("pid")
        if pid is not None and int(pid) != os.getpid() and process_alive(int(pid)):
            continue
        if pid is None:
            try:
                if time.time() - path.stat().st_mtime < KEEP_RECENT_S:
                    continue
            except OSError:
                continue
        if pid is not None and int(pid) == os.getpid():
            continue  # this process's own conversion
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


@dataclass(frozen=True)
class Limits:
    """The cache's bounds: gigabytes (10⁹ bytes) on disk and days since an entry's last use."""

    max_gb: float = DEFAULT_MAX_GB
    max_days: float = DEFAULT_MAX_DAYS

    @classmethod
    def from_environment(cls) -> Limits:
        """``CACHE_MAX_GB`` and ``CACHE_MAX_DAYS`` of the make command line (``$IMUCHAR_CACHE_MAX_*``), checked."""
        values = {}
        for env, field_name, default, make_name in ((MAX_GB_ENV, "max_gb", DEFAULT_MAX_GB, "CACHE_MAX_GB"),
                                                     (MAX_DAYS_ENV, "max_days", DEFAULT_MAX_DAYS, "CACHE_MAX_DAYS")):
            text = os.environ.get(env, "").strip()
            if not text:
                values[field_name] = default
                continue
            try:
                value = float(text)
            except ValueError:
                value = float("nan")
            if not (value >= 0 and value != float("inf")):
                raise ImucharError(f"{make_name}={text!r} is not a number ≥ 0; give e.g. {make_name}={default:g} "
                                   f"(the default) or leave it out")
            values[field_name] = value
        return cls(**values)


def _entry_size(folder: Path) -> int:
    total = 0
    for path in folder.iterdir():
        try:
            total += path.stat().st_size
        except OSError:
            pass
    return total


def _last_used(folder: Path) -> float:
    for path in (folder / USED, folder / "meta.json", folder):
        try:
            return path.stat().st_mtime
        except OSError:
            continue
    return 0.0


def evict(root: Path, limits: Limits, *, now: float | None = None) -> list[Path]:
    """Remove entries unused for ``limits.max_days``, then the least recently used while over ``limits.max_gb``."""
    now = time.time() if now is None else now
    root = Path(root)
    try:
        entries = [p for p in root.iterdir() if p.is_dir() and re.fullmatch(r"[0-9a-f]{32}", p.name)]
    except OSError:
        return []
    info = sorted(((_last_used(p), _entry_size(p), p) for p in entries), key=lambda e: e[0])
    removed, kept, total = [], [], 0
    for used, size, path in info:
        if now - used > limits.max_days * 86400.0:
            discard(path)
            removed.append(path)
        else:
            kept.append((used, size, path))
            total += size
    for used, size, path in kept:  # oldest first
        if total <= limits.max_gb * 1e9:
            break
        if now - used < KEEP_RECENT_S:
            continue
        discard(path)
        removed.append(path)
        total -= size
    return removed


def clean(root: Path, limits: Limits | None = None) -> list[Path]:
    """The start-of-build tidy: temporaries of dead writers, then eviction. Returns what was removed."""
    root = Path(root)
    if not root.is_dir():
        return []
    removed = clean_temporaries(root)
    removed += evict(root, limits or Limits.from_environment())
    return removed


def read_meta(folder: Path) -> dict:
    """An entry's ``meta.json``; CacheCorrupt when it is missing, unreadable or not an object."""
    try:
        meta = json.loads((folder / "meta.json").read_text())
    except (OSError, ValueError) as exc:
        raise CacheCorrupt(f"meta.json cannot be read ({exc})") from None
    if not isinstance(meta, dict):
        raise CacheCorrupt("meta.json is not an object")
    return meta
