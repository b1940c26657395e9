"""The Allan variance kernels: the phase, then the sums of squared second differences per averaging factor.

The phase ``x = cumsum(rate − mean)`` (in sample units) is the only full-length array; it is streamed in
cache-sized blocks, every τ reusing a block while it is in cache: a fused compiled kernel with numba, a
blocked numpy kernel without (see :mod:`imuchar_helpers.analysis.allan`).
"""

from __future__ import annotations

import math
import mmap
import tempfile

import numpy as np

from imuchar_helpers.analysis.allan.inputs import raise_nonfinite
from imuchar_helpers.errors import ImucharError

try:  # optional: a fused compiled kernel; the pure-numpy kernel gives the same numbers, ~3x slower
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None

#: Phase samples per cache block: 64 Ki float64 = 512 KiB per window, so the
#: block, its halo and the difference buffers sit in a 4 MiB L2 cache.
BLOCK_SAMPLES = 1 << 16

#: Averaging factors up to this share of the block use the "near" kernel (one
#: contiguous block plus halo); larger ones stream rows that are m apart.
_NEAR_LIMIT = BLOCK_SAMPLES // 4

#: Phase arrays larger than this (bytes) live in a memory-mapped scratch file instead of anonymous
#: memory: the kernels stream it in blocks, so the pages it holds are file-backed and reclaimable.
PHASE_IN_MEMORY_BYTES = 256 << 20

#: Whether the compiled kernel is available (numba installed).
HAS_NUMBA = numba is not None

__all__ = ["BLOCK_SAMPLES", "HAS_NUMBA", "PHASE_IN_MEMORY_BYTES", "allan_variances"]


def allan_variances(values: np.ndarray, ms: np.ndarray, n_samples: int, overlapping: bool, fused: bool,
                    block_samples: int):
    """Allan variance of every column of ``values`` at every m, and the number of terms per m."""
    n_channels = values.shape[1]
    n_phase = n_samples + 1
    avar = np.empty((ms.size, n_channels))
    scratch = _phase_buffer(n_phase)
    phase = scratch[1]
    for column in range(n_channels):
        channel = values[:, column]
        mean = float(channel.mean())
        if not math.isfinite(mean):
            raise_nonfinite(values, "allan_deviation")
        if fused:
            _phase_fused(channel, mean, phase)
        else:
            _phase_in_samples(channel, mean, phase)
        if not math.isfinite(phase[-1]):
            raise_nonfinite(values, "allan_deviation")
            raise ImucharError(
                f"allan_deviation: channel {column} overflows float64 when integrated; rescale the rate"
            )
        if overlapping:
            sums = _oavar_sums_fused(phase, ms) if fused else _oavar_sums(phase, ms, block_samples)
            n_terms = n_phase - 2 * ms
            avar[:, column] = sums / (2.0 * n_terms * ms.astype(float) ** 2)
        else:
            avar[:, column], n_terms = _avar_nonoverlapping(phase, ms)
    del phase
    scratch[0].close()
    return avar, n_terms


def _phase_buffer(n_phase: int):
    """(closer, array) of ``n_phase`` float64: in memory when small, else a memory-mapped scratch file."""
    class _Nothing:
        def close(self):
            pass

    if n_phase * 8 <= PHASE_IN_MEMORY_BYTES:
        return _Nothing(), np.empty(n_phase)

    handle = tempfile.TemporaryFile(prefix="imuchar-phase-")  # unlinked at once: nothing is left behind
    handle.truncate(n_phase * 8)
    mapped = mmap.mmap(handle.fileno(), n_phase * 8)

    class _Closer:
        def close(self):
            try:
                mapped.close()
            except BufferError:  # a view is still alive; the mapping goes with it
                pass
            handle.close()

    return _Closer(), np.frombuffer(mapped, dtype=np.float64)


def _phase_in_samples(channel: np.ndarray, mean: float, out: np.ndarray) -> np.ndarray:
    """Phase in sample units, ``x_0 = 0``, ``x_k = Σ_{j<k} (r_j − mean r)``, written into ``out`` (N + 1).

    Working in samples (no ×1/fs) saves a full pass; the division by m in the
    deviation restores the rate unit exactly.
    """
    out[0] = 0.0
    np.subtract(channel, mean, out=out[1:])
    np.cumsum(out[1:], out=out[1:])
    return out


def _oavar_sums(phase: np.ndarray, ms: np.ndarray, block: int = BLOCK_SAMPLES) -> np.ndarray:
    """Σ_i (x_{i+2m} − 2x_{i+m} + x_i)², i = 0..N−2m−1, for each m, in one streaming pass per m.

    The second difference is formed as the difference of first differences
    ``d_i = x_{i+m} − x_i``: ``d_{i+m} − d_i``. That is three vector operations
    per sample (two subtractions and a sum of squares) on cache-resident
    blocks, with no temporaries larger than a block. Block partial sums are
    added with ``math.fsum`` so the total keeps full float64 accuracy.

    The sum of squares is ``numpy.einsum``, not ``numpy.dot``: OpenBLAS
    threads its dot product, and on a shared machine those threads wait for
    busy cores, which made the kernel up to ten times slower at random.
    """
    n_phase = phase.size
    near_limit = max(1, min(_NEAR_LIMIT, block // 4))
    near = [(j, int(m)) for j, m in enumerate(ms) if m <= near_limit]
    far = [(j, int(m)) for j, m in enumerate(ms) if m > near_limit]
    partial: list[list[float]] = [[] for _ in ms]

    if near:
        # One pass over the phase in blocks; every small m reuses the block while it is in cache.
        diff_buf = np.empty(block + near_limit)
        second_buf = np.empty(block)
        n_terms_max = n_phase - 2 * near[0][1]
        for start in range(0, n_terms_max, block):
            for j, m in near:
                length = min(block, n_phase - 2 * m - start)
                if length <= 0:
                    continue
                first = diff_buf[: length + m]
                np.subtract(phase[start + m : start + length + 2 * m], phase[start : start + length + m], out=first)
                second = second_buf[:length]
                np.subtract(first[m : m + length], first[:length], out=second)
                partial[j].append(float(np.einsum("i,i->", second, second)))

    if far:
        prev_buf = np.empty(block)
        next_buf = np.empty(block)
        second_buf = np.empty(block)
        for j, m in far:
            n_terms = n_phase - 2 * m
            # Rows i = offset + k·m share first differences: d(row k+1) is the "next" of row k.
            for offset in range(0, m, block):
                width = min(block, m - offset)
                if offset >= n_terms:
                    break
                prev = prev_buf[:width]
                np.subtract(phase[offset + m : offset + m + width], phase[offset : offset + width], out=prev)
                row_start = offset
                while row_start < n_terms:
                    length = min(width, n_terms - row_start)
                    nxt = next_buf[:length]
                    np.subtract(
                        phase[row_start + 2 * m : row_start + 2 * m + length],
                        phase[row_start + m : row_start + m + length],
                        out=nxt,
                    )
                    second = second_buf[:length]
                    np.subtract(nxt, prev[:length], out=second)
                    partial[j].append(float(np.einsum("i,i->", second, second)))
                    prev_buf, next_buf = next_buf, prev_buf
                    prev = prev_buf[:length]
                    row_start += m
    return np.array([math.fsum(p) for p in partial])


def _avar_nonoverlapping(phase: np.ndarray, ms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """NIST SP 1065 eq. (7) on the phase in samples: (σ² in rate unit², number of terms)."""
    avar = np.empty(ms.size)
    n_terms = np.empty(ms.size, dtype=np.int64)
    for j, m in enumerate(ms):
        decimated = phase[:: int(m)]
        second = decimated[2:] - 2.0 * decimated[1:-1] + decimated[:-2]
        n_terms[j] = second.size
        avar[j] = math.fsum(second * second) / (2.0 * second.size * float(m) ** 2)
    return avar, n_terms


#: Phase samples per block of the compiled kernel: the windows of all τ of a
#: block (≈ 25 × 16 KiB) stay in L2 while the block is processed (2048 was the
#: fastest of 512..8192 on a 10-million-sample octave run).
_FUSED_BLOCK = 2048

if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _phase_fused(channel, mean, out):  # pragma: no cover - compiled
        # Sequential running sum, as numpy.cumsum (and allantools) do, fused with the mean removal.
        acc = 0.0
        out[0] = 0.0
        for k in range(channel.size):
            acc += channel[k] - mean
            out[k + 1] = acc
        return out

    @numba.njit(cache=True, nogil=True, fastmath={"reassoc"})
    def _block_sum(phase, start, stop, m):  # pragma: no cover - compiled
        # "reassoc" lets LLVM vectorize with several partial sums (more accurate than one running sum).
        # Slices with a non-negative loop index: no wrap-around checks, so the loop vectorizes.
        late = phase[start + 2 * m : stop + 2 * m]
        middle = phase[start + m : stop + m]
        early = phase[start:stop]
        acc = 0.0
        for i in range(early.size):
            second = (late[i] - 2.0 * middle[i]) + early[i]
            acc += second * second
        return acc

    @numba.njit(cache=True, nogil=True)
    def _oavar_block_sums_fused(phase, ms, block):  # pragma: no cover - compiled
        # Blocks outer, τ inner: the block's phase is read from memory once and reused by every m.
        n_phase = phase.size
        n_terms_max = n_phase - 2 * ms[0]
        n_blocks = (n_terms_max + block - 1) // block
        sums = np.zeros((n_blocks, ms.size))
        for b in range(n_blocks):
            start = b * block
            for j in range(ms.size):
                m = ms[j]
                stop = min(start + block, n_phase - 2 * m)
                if stop <= start:
                    break  # ms ascending: larger m have even fewer terms
                sums[b, j] = _block_sum(phase, start, stop, m)
        return sums


#: Averaging factors above this are "far": their three windows of a block lie in three distant parts of the
#: phase, so nothing is reused from cache between τ and what counts is long sequential runs per window. They
#: get a second pass with ``_FAR_BLOCK``-sample blocks (32 Ki: 256 KiB runs per window, which the hardware
#: prefetchers follow); with 2 Ki blocks a dense grid's hundreds of far τ interleave hundreds of short runs.
_FAR_FROM = 8192
_FAR_BLOCK = 1 << 15


def _oavar_sums_fused(phase: np.ndarray, ms: np.ndarray) -> np.ndarray:
    """Compiled kernel: the sums of :func:`_oavar_sums` with no buffers at all.

    One pass over the phase for all near τ (blocks reused in cache by every τ),
    one for all far τ (longer blocks); each sum is the exact ``math.fsum`` of
    its block partial sums.
    """
    ms = np.ascontiguousarray(ms, dtype=np.int64)
    sums = np.empty(ms.size)
    for chosen, block in ((ms <= _FAR_FROM, _FUSED_BLOCK), (ms > _FAR_FROM, _FAR_BLOCK)):
        if chosen.any():
            block_sums = _oavar_block_sums_fused(phase, ms[chosen], block)
            sums[chosen] = [math.fsum(block_sums[:, j]) for j in range(block_sums.shape[1])]
    return sums
