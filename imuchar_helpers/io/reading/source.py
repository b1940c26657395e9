"""A CSV file before it is parsed: what it is (:func:`check_source`), its text (:func:`open_text`, :func:`raw_bytes`),
and what is wrong with its bytes or its gzip data, in one line.
"""

from __future__ import annotations

import errno
import gzip
import io
import os
import stat
import zlib
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.validation import FILE_KINDS


def check_source(path: str | Path, *, content: bool = True) -> Path:
    """``path`` when it is a non-empty regular file that can be read, else one line saying what it is instead.

    Cheap (a stat and, with ``content``, the first bytes, which must look like CSV text),
    so the build can call it before it starts a kernel.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if path.is_symlink():
            raise ImucharError(f"{path}: a symbolic link to {os.readlink(path)}, which does not exist; point the "
                               "manifest at the real file") from None
        raise ImucharError(f"{path}: file not found; check the run's csv path in the manifest (relative to the "
                           "manifest's folder)") from None
    except OSError as exc:
        raise ImucharError(f"{path}: {_os_reason(exc)}") from None
    kind = FILE_KINDS.get(stat.S_IFMT(st.st_mode))
    if kind is not None:
        fix = (
            "point the manifest at the CSV file inside it"
            if kind == "a folder"
            else "copy the recording into a regular file"
        )
        raise ImucharError(f"{path}: is {kind}, not a CSV file; {fix}")
    if st.st_size == 0:
        raise ImucharError(f"{path}: the file is empty; point the manifest at a CSV with data rows")
    if not content:
        return path
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
    except OSError as exc:
        raise ImucharError(f"{path}: {_os_reason(exc)}") from None
    _check_magic(path, head)
    return path


def _os_reason(exc: OSError) -> str:
    reasons = {
        errno.ELOOP: "a symbolic link loop (the link points back to itself); point the manifest at the real file",
        errno.EACCES: "permission denied; make the file readable (chmod a+r) or copy it somewhere you can read",
        errno.ENAMETOOLONG: "the path is too long; move the file to a shorter path",
        errno.ENOTDIR: "a part of the path is a file, not a folder; check the csv path in the manifest",
        errno.EIO: "the disk reported an input/output error; copy the file from a good source",
    }
    return reasons.get(exc.errno, f"cannot be read ({exc.strerror or exc}); check the file")


def _check_magic(path: Path, head: bytes) -> None:
    """Name what a file is when its first bytes say it is not CSV text."""
    gz = path.suffix == ".gz"
    if head[:2] == b"\x1f\x8b" and not gz:
        raise ImucharError(
            f"{path}: is gzip-compressed data named {path.suffix or 'without .gz'}; rename it to {path.name}.gz"
        )
    if gz and head[:2] != b"\x1f\x8b":
        raise ImucharError(
            f"{path}: is named .gz but is not gzip data; rename it without .gz if it is plain text, or copy it again"
        )
    if gz:
        return
    if head[:4] == b"PK\x03\x04":
        raise ImucharError(
            f"{path}: is a ZIP archive (or an Excel workbook), not CSV text; unzip it, or export the sheet as CSV"
        )
    if head[:4] == b"PAR1":
        raise ImucharError(f'{path}: is a Parquet file, not CSV text; set format = "parquet" in the layout\'s [layout]')
    for magic, what, fmt in (
        (b"#ROSBAG", "a ROS 1 bag", "rosbag"),
        (b"\x89MCAP", "an MCAP (ROS 2) bag", "rosbag"),
        (b"SQLite format 3\x00", "an SQLite file (a ROS 2 .db3 bag?)", "rosbag"),
        (b"ULog", "a PX4 ULog", "ulog"),
    ):
        if head.startswith(magic):
            raise ImucharError(
                f'{path}: is {what}, not CSV text; set format = "{fmt}" in the layout\'s [layout] '
                "(make new-layout FILE=... writes one)"
            )
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ImucharError(f"{path}: is UTF-16 text; save it as UTF-8 (in a spreadsheet: CSV UTF-8)")
    sample = head[:512]
    if (
        len(sample) >= 8
        and (sample[1::2].count(0) > 0.4 * len(sample[1::2]) or sample[0::2].count(0) > 0.4 * len(sample[0::2]))
        and sample.count(0) < 0.9 * len(sample)
    ):
        raise ImucharError(
            f"{path}: looks like UTF-16 text without a byte-order mark (every other byte is zero); save it as UTF-8"
        )
    if head.lstrip(b"\xef\xbb\xbf").startswith(b"LabVIEW Measurement"):
        raise ImucharError(
            f'{path}: is a LabVIEW measurement (.lvm) file, not a plain CSV; set format = "lvm" '
            "in the layout's [layout] (its columns are the channel names)"
        )


def open_text(path: Path) -> io.TextIOBase:
    """The (decompressed) file as UTF-8 text, a byte-order mark dropped, line ends kept."""
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig", newline="")
    return path.open("r", encoding="utf-8-sig", newline="")


def raw_bytes(path: Path) -> bytes:
    """The file's text bytes (decompressed), for the slow exact pass on a file that failed; one line on a bad gzip."""
    try:
        data = path.read_bytes()
        return gzip.decompress(data) if path.suffix == ".gz" else data
    except (OSError, EOFError, zlib.error) as exc:
        raise ImucharError(gzip_reason(path, exc)) from None


def gzip_reason(path: Path, exc: BaseException) -> str:
    """One line on a failed read of ``path``: truncated, trailing or corrupt gzip data, else the OS's reason."""
    text = str(exc)
    if isinstance(exc, EOFError) or "end-of-stream" in text:
        return (f"{path}: the gzip data is truncated (it ends before its end marker: an interrupted copy or download); "
                "copy the file again")
    if "Not a gzipped file" in text:
        return (f"{path}: has bytes after the end of its gzip data (trailing garbage); copy the file again or "
                "recompress "
                "it (gunzip -c | gzip)")
    if "CRC" in text or "length" in text or isinstance(exc, zlib.error) or "Error -3" in text:
        return f"{path}: the gzip data is corrupt ({text}); copy the file again"
    return (
        f"{path}: {_os_reason(exc)}"
        if isinstance(exc, OSError) and exc.errno
        else f"{path}: cannot be read ({text}); check the file"
    )


def bytes_fault(path: Path) -> str | None:
    """What is wrong with the file's bytes as UTF-8 CSV text (bad UTF-8, NUL bytes), with the line; None if nothing."""
    data = raw_bytes(path)
    nul = data.find(b"\0")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        tail = len(data) - nul
        if not data[nul:].strip(b"\0\r\n\t "):
            return (
                f"{path} line {line}: the file ends in {tail} NUL bytes (what a power cut leaves behind a "
                "recording); "
                f"keep the lines before it, e.g. head -n {line - 1} (or cut the gzip's text the same way)"
            )
        return f"{path} line {line}: holds NUL bytes (binary data inside the text); repair or delete the line"
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        byte = data[exc.start]
        return (
            f"{path} line {line}: byte 0x{byte:02X} is not UTF-8 (the file looks Latin-1 or Windows-1252 encoded, "
            "e.g. a '°' or 'µ' from a spreadsheet); save it as UTF-8"
        )
    return None


def check_unchanged(path: Path, before: os.stat_result) -> None:
    """Raise when ``path`` is no longer the file ``before`` describes (its inode, size or modification time moved)."""
    after = os.stat(path)
    if (before.st_ino, before.st_size, before.st_mtime_ns) != (after.st_ino, after.st_size, after.st_mtime_ns):
        raise ImucharError(
            f"{path}: the file changed while it was being read (it is still being written or copied); "
            "wait until it is complete and build again"
        )
