"""The cache's keys: the digest of the input's bytes (memoised), of the layout, the devices and the io code."""

from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
from pathlib import Path

from imuchar_helpers.io.layout import Layout
from imuchar_helpers.io.outputs import sha256_file

#: Bump when the cache's content or layout changes (2: every entry lists its files' sizes and CRCs).
CACHE_VERSION = 2
#: The io package, whose source is part of every key (a change of a reader invalidates every cache).
IO_PACKAGE = Path(__file__).resolve().parent.parent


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
    """Whether a ``stat`` mode is a regular file's."""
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
    atomic_json(memo, stamp | {"sha256": digest})
    return digest


def code_digest() -> str:
    """SHA-256 of every module of the io package (by its path inside the package and its bytes)."""
    digest = hashlib.sha256()
    for source in sorted(IO_PACKAGE.rglob("*.py")):
        digest.update(source.relative_to(IO_PACKAGE).as_posix().encode() + b"\0" + source.read_bytes())
    return digest.hexdigest()


def cache_key(path: str | Path, layout: Layout, devices, root: str | Path) -> str:
    """The cache key of ``path`` read through ``layout`` for ``devices`` (hex, 32 characters)."""
    chosen = list(devices) if devices is not None else list(layout.devices)
    parts = {"version": CACHE_VERSION, "input": input_sha256(path, root), "layout": sha256_file(layout.path),
             "devices": chosen, "code": code_digest()}
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:32]


def atomic_json(path: Path, value) -> None:
    """Write ``value`` as JSON to ``path`` durably: a temporary file beside it, fsync'd, renamed into place."""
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
