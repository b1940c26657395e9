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
A text file larger than ``conversion.IN_MEMORY_LIMIT_BYTES`` is converted in chunks
(pyarrow's streaming CSV reader, ``chunked.CHUNK_BYTES`` at a time) straight into the
cache files, with the same checks as :func:`imuchar_helpers.io.reading.read_run`
(finite values, time never going backwards, repeated timestamps counted); the
whole file never sits in memory. Smaller files, and every other format, go
through ``read_run`` itself.

The package's parts
-------------------
:mod:`~imuchar_helpers.io.cache.entries` (:func:`cached_run`, :func:`load`),
:mod:`~imuchar_helpers.io.cache.keys` (the key and the memoised input digest),
:mod:`~imuchar_helpers.io.cache.conversion` (an entry written and renamed into place),
:mod:`~imuchar_helpers.io.cache.chunked` (the streaming conversion), :mod:`~imuchar_helpers.io.cache.arrays`
(the ``.npy`` files) and :mod:`~imuchar_helpers.io.cache.notices` (its lines on the terminal).
"""

from imuchar_helpers.io.cache.entries import CACHE_ENV, cached_run, default_root, load
from imuchar_helpers.io.cache.keys import CACHE_VERSION, cache_key, input_sha256, stat_is_regular, tree_sha256

__all__ = [
    "CACHE_ENV",
    "CACHE_VERSION",
    "cache_key",
    "cached_run",
    "default_root",
    "input_sha256",
    "load",
    "stat_is_regular",
    "tree_sha256",
]
