"""The cache's ``.npy`` files, written with ``write()`` (never through a memory map, so a full disk raises at once)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.reading import RunData

#: Bytes of every ``.npy`` header the cache writes (fixed, so a file's header can be rewritten in place).
NPY_HEADER_BYTES = 128


def write_arrays(data: RunData, folder: Path) -> None:
    """The arrays as ``.npy`` files, written with ``write()`` (never through a memory map: a full disk raises here)."""
    np.save(folder / "time.npy", np.ascontiguousarray(data.time_s, dtype=np.float64))
    for name, clock in data.clocks.items():
        np.save(folder / f"clock_{name}.npy", np.ascontiguousarray(clock, dtype=np.float64))
    with open(folder / "channels.npy", "wb") as handle:
        handle.write(npy_header({"descr": "<f8", "fortran_order": False, "shape": (data.channels.shape[1], len(data))}))
        for column in data.channels.columns:  # one row per channel, one channel in memory at a time
            handle.write(np.ascontiguousarray(data.channels[column].to_numpy(dtype=np.float64), dtype="<f8").data)


class GrowingNpy:
    """A 1-D float64 ``.npy`` written in appended chunks, its header fixed up at the end."""

    def __init__(self, path: Path):
        self.path = path
        self.handle = open(path, "wb")
        self.handle.write(b"\0" * NPY_HEADER_BYTES)
        self.count = 0

    def append(self, values: np.ndarray) -> None:
        """Append ``values`` to the file as little-endian float64."""
        self.handle.write(np.ascontiguousarray(values, dtype="<f8").tobytes())
        self.count += values.size

    def close(self) -> None:
        """Write the header for the values appended and close the file."""
        self.handle.seek(0)
        self.handle.write(npy_header({"descr": "<f8", "fortran_order": False, "shape": (self.count,)}))
        self.handle.close()


def npy_header(header: dict) -> bytes:
    """A ``.npy`` version 1.0 header of exactly :data:`NPY_HEADER_BYTES` bytes for ``header``."""
    text = repr(header).encode("latin1")
    pad = NPY_HEADER_BYTES - 10 - len(text) - 1
    if pad < 0:
        raise ImucharError("cache: array header too long")  # pragma: no cover - shapes are short
    return b"\x93NUMPY\x01\x00" + (NPY_HEADER_BYTES - 10).to_bytes(2, "little") + text + b" " * pad + b"\n"
