"""Allan deviation of rate signals (gyro in deg/s, accelerometer in m/s²), fast and exact.

The overlapping Allan variance of NIST SP 1065 eq. (11) is computed on the
phase ``x = cumsum(rate)/fs`` (the integrated angle or velocity), exactly as
``allantools.oadev(rate, rate=fs, data_type="freq")`` does, but without its
full-length temporaries per τ: the phase is computed once (the only
full-length array), then streamed in cache-sized blocks, every τ reusing a
block while it is in cache.

* With numba installed (the default engine), a fused compiled kernel reads
  the three phase windows and accumulates the squared second differences in
  registers: about 16× faster than allantools on 10 million samples
  (bench/bench_allan.py).
* Without numba, a blocked numpy kernel does three vector operations per
  sample and τ on block-sized buffers: about 6× faster than allantools.

Both agree with allantools to ~1e-15. Confidence bounds come from Greenhall's
equivalent degrees of freedom and χ² quantiles (NIST SP 1065 sec. 5.3 and
eq. 45), with the EDF computed once per τ.

Conventions
-----------
* ``N`` rate samples give ``N + 1`` phase points (the phase starts at zero).
* ``τ = m/fs`` with an integer averaging factor ``m ≥ 1``. The largest usable
  ``m`` satisfies ``N − 2m ≥ 1``, i.e. the sum has at least two second
  differences; this is the range allantools keeps (it drops single-term
  estimates). A single-term estimate would have one degree of freedom at best.
* The mean rate is removed before integration (as allantools does): it does not
  change the Allan variance in exact arithmetic but keeps the phase small.

References
----------
.. [1] W. J. Riley, "Handbook of Frequency Stability Analysis", NIST Special
   Publication 1065, 2008: eq. (7) non-overlapping and eq. (11) overlapping
   Allan variance; sec. 5.3 and eq. (45) confidence intervals.
.. [2] C. A. Greenhall and W. J. Riley, "Uncertainty of stability variances
   based on finite differences", Proc. 35th PTTI Meeting, 2003 (the EDF
   algorithm implemented by ``allantools.edf_greenhall``).
.. [3] IEEE Std 952-1997, Annex C (Allan variance of inertial sensors).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import allantools
import numpy as np
import pandas as pd
import scipy.stats

import imuchar_helpers.progress as progress
from imuchar_helpers.errors import ImucharError, ImucharWarning, positive_number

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

#: Samples per block of the validation and resampling passes (8 MiB of float64).
_CHECK_BLOCK = 1 << 20

#: Phase arrays larger than this (bytes) live in a memory-mapped scratch file instead of anonymous
#: memory: the kernels stream it in blocks, so the pages it holds are file-backed and reclaimable.
PHASE_IN_MEMORY_BYTES = 256 << 20

#: Points per decade of ``taus="dense"``.
DENSE_PER_DECADE = 20

#: Greenhall noise exponents α (S_y(f) ∝ f**α) accepted by ``noise_model``.
NOISE_ALPHA = {
    "white_pm": 2,  # quantization (σ ∝ 1/τ)
    "flicker_pm": 1,
    "white": 0,  # white rate noise: angle / velocity random walk (σ ∝ τ^-½)
    "flicker": -1,  # bias instability (flat σ)
    "random_walk": -2,  # rate random walk (σ ∝ τ^+½)
}


@dataclass(frozen=True, eq=False)
class AllanResult:
    """Allan deviation of one or more channels on a common τ grid.

    Per-τ quantities (``tau_s``, ``n_terms``) have shape ``(n_tau,)``.
    Per-estimate quantities (``adev``, ``lower``, ``upper``, ``edf``) have shape
    ``(n_tau,)`` for a 1-D input and ``(n_tau, n_channels)`` for a 2-D input.
    Arrays are read-only.

    Attributes
    ----------
    tau_s : numpy.ndarray
        Averaging times τ = m/fs, s.
    adev : numpy.ndarray
        Allan deviation σ(τ), in the unit of the input rate (deg/s, m/s², ...).
    lower, upper : numpy.ndarray
        χ² confidence bounds on σ(τ) at ``confidence``, same unit as ``adev``.
    n_terms : numpy.ndarray
        Number of second differences in each sum (N − 2m overlapping,
        ⌊N/m⌋ − 1 non-overlapping), integers.
    edf : numpy.ndarray
        Equivalent degrees of freedom used for the bounds (Greenhall).
    fs_hz : float
        Sampling rate of the input, Hz.
    confidence : float
        Two-sided confidence level of ``lower``/``upper`` (0.683 ≈ 1σ).
    overlapping : bool
        True for the overlapping estimator (NIST SP 1065 eq. 11), False for eq. 7.
    noise_model : str
        Noise type assumed for the EDF ("white", "flicker", ... or "auto").
    """

    tau_s: np.ndarray
    adev: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    n_terms: np.ndarray
    edf: np.ndarray
    fs_hz: float = float("nan")
    confidence: float = 0.683
    overlapping: bool = True
    noise_model: str = "white"
    m: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        for name in ("tau_s", "adev", "lower", "upper", "n_terms", "edf", "m"):
            value = getattr(self, name)
            if value is None:
                value = np.round(self.tau_s * self.fs_hz).astype(np.int64)
            value = np.array(value, copy=True)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def avar(self) -> np.ndarray:
        """Allan variance σ²(τ), in the input unit squared."""
        return self.adev**2

    @property
    def n_channels(self) -> int:
        """Number of channels (1 for a 1-D input)."""
        return 1 if self.adev.ndim == 1 else self.adev.shape[1]

    def channel(self, index: int) -> "AllanResult":
        """The 1-D result of one channel (column ``index`` of a 2-D input)."""
        if self.adev.ndim == 1:
            if index not in (0, -1):
                raise ImucharError(f"AllanResult.channel({index}): the result has one channel; use 0")
            return self
        if not -self.n_channels <= index < self.n_channels:
            raise ImucharError(
                f"AllanResult.channel({index}): the result has {self.n_channels} channels; use 0..{self.n_channels - 1}"
            )
        return AllanResult(
            tau_s=self.tau_s,
            adev=self.adev[:, index],
            lower=self.lower[:, index],
            upper=self.upper[:, index],
            n_terms=self.n_terms,
            edf=self.edf[:, index],
            fs_hz=self.fs_hz,
            confidence=self.confidence,
            overlapping=self.overlapping,
            noise_model=self.noise_model,
            m=self.m,
        )

    def to_frame(self, channel_names=None) -> pd.DataFrame:
        """Tidy table, one row per (channel, τ), for CSV export.

        Parameters
        ----------
        channel_names : sequence of str, optional
            One name per channel (e.g. ``("x", "y", "z")``). Defaults to
            ``"0"``, ``"1"``, ... .

        Returns
        -------
        pandas.DataFrame
            Columns ``channel``, ``tau_s`` (s), ``adev``, ``adev_lower``,
            ``adev_upper`` (input unit), ``n_terms``, ``edf``.
        """
        if channel_names is None:
            channel_names = [str(i) for i in range(self.n_channels)]
        elif isinstance(channel_names, str):
            channel_names = [channel_names]
        channel_names = list(channel_names)
        if len(channel_names) != self.n_channels:
            raise ImucharError(
                f"to_frame: got {len(channel_names)} channel names {channel_names} for "
                f"{self.n_channels} channels; pass one name per column"
            )
        frames = []
        for index, name in enumerate(channel_names):
            one = self.channel(index)
            frames.append(
                pd.DataFrame(
                    {
                        "channel": name,
                        "tau_s": one.tau_s,
                        "adev": one.adev,
                        "adev_lower": one.lower,
                        "adev_upper": one.upper,
                        "n_terms": one.n_terms.astype(np.int64),
                        "edf": one.edf,
                    }
                )
            )
        return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------- validation


def _check_fs(fs, where: str) -> float:
    return positive_number(fs, f"{where}: fs [Hz]")


def _raise_nonfinite(values: np.ndarray, where: str) -> None:
    # Channel by channel in blocks (no full-length boolean array); only a bad channel is looked at whole.
    bad_channel = next((j for j in range(values.shape[1]) for s in range(0, values.shape[0], _CHECK_BLOCK)
                        if not np.isfinite(values[s:s + _CHECK_BLOCK, j]).all()), None)
    if bad_channel is None:
        return
    bad = np.flatnonzero(~np.isfinite(values[:, bad_channel]))
    raise ImucharError(
        f"{where}: channel {bad_channel} has {bad.size} NaN/inf values (first at sample {int(bad[0])}); "
        f"remove or fill gaps before Allan analysis"
    )


def _as_rate_matrix(rate, where: str, *, check_finite: bool = True) -> tuple[np.ndarray, bool]:
    """The rate as a float64 (n_samples, n_channels) array, and whether the input was 1-D."""
    try:
        values = np.asarray(rate, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ImucharError(f"{where}: rate is not numeric ({exc}); pass a 1-D or 2-D array of rates") from None
    if values.ndim == 1:
        one_d = True
        values = values[:, None]
    elif values.ndim == 2:
        one_d = False
        if values.shape[1] > values.shape[0]:
            raise ImucharError(
                f"{where}: rate has shape {values.shape}, more channels than samples; channels must be columns "
                f"(n_samples × n_channels), pass rate.T"
            )
    else:
        raise ImucharError(
            f"{where}: rate has {values.ndim} dimensions (shape {values.shape}); pass a 1-D channel or a 2-D "
            f"(n_samples × n_channels) array"
        )
    if values.shape[1] == 0:
        raise ImucharError(f"{where}: rate has no channels (shape {values.shape})")
    if check_finite:
        _raise_nonfinite(values, where)
    return values, one_d


def max_averaging_factor(n_samples: int) -> int:
    """Largest m with ``n_samples − 2m ≥ 1`` (at least two second differences), as allantools keeps."""
    return (int(n_samples) - 1) // 2


def averaging_factors(n_samples: int, fs: float, taus="octave", *, overlapping: bool = True) -> np.ndarray:
    """Integer averaging factors m (τ = m/fs) for a record of ``n_samples`` rate samples.

    Parameters
    ----------
    n_samples : int
        Number of rate samples N.
    fs : float
        Sampling rate, Hz.
    taus : {"octave", "decade", "dense"} or int or array_like
        * ``"octave"``: m = 1, 2, 4, 8, ... (allantools "octave").
        * ``"decade"``: m = 1, 2, 4, 10, 20, 40, 100, ... (1, 2, 4 × 10^k, the
          Stable32-like spacing of allantools "decade").
        * ``"dense"``: ``DENSE_PER_DECADE`` (20) log-spaced points per decade;
          an int k gives k per decade. Rounded to unique integers, so short τ
          has fewer points (m = 1, 2, 3, ...), and the last point is m_max.
        * array_like: explicit τ in seconds, rounded to the nearest integer m
          (half to even, like allantools); duplicates are removed and τ outside
          [1/fs, m_max/fs] is dropped with an :class:`ImucharWarning`.

        In all cases m ≤ m_max = ⌊(N − 1)/2⌋ (N − 2m ≥ 1, at least two
        overlapping second differences).
    overlapping : bool, default True
        For the non-overlapping estimator, m is further limited to
        ⌊N/m⌋ − 1 ≥ 2 (at least two non-overlapping second differences), the
        range allantools.adev keeps.

    Returns
    -------
    numpy.ndarray
        Sorted unique int64 averaging factors.
    """
    m_max = max_averaging_factor(n_samples)
    if m_max < 1:
        raise ImucharError(
            f"record too short for Allan deviation: {n_samples} samples, need at least 3 (N − 2m ≥ 1 at m = 1)"
        )
    if isinstance(taus, str):
        kind = taus.lower()
        if kind == "octave":
            m = 2 ** np.arange(int(math.floor(math.log2(m_max))) + 1)
        elif kind == "decade":
            decades = 10 ** np.arange(int(math.floor(math.log10(m_max))) + 1)
            m = np.outer(decades, [1, 2, 4]).ravel()
        elif kind == "dense":
            m = _log_spaced(m_max, DENSE_PER_DECADE)
        else:
            raise ImucharError(
                f"taus={taus!r} is not a known grid; use 'octave', 'decade', 'dense', a per-decade count or "
                f"an array of τ in seconds"
            )
    elif isinstance(taus, (int, np.integer)) and not isinstance(taus, bool):
        if taus < 1:
            raise ImucharError(f"taus={taus}: a per-decade point count must be ≥ 1")
        m = _log_spaced(m_max, int(taus))
    else:
        try:
            tau_values = np.atleast_1d(np.asarray(taus, dtype=np.float64))
        except (TypeError, ValueError):
            raise ImucharError(f"taus={taus!r} is not a grid name or an array of τ in seconds") from None
        if tau_values.ndim != 1 or tau_values.size == 0:
            raise ImucharError(f"taus must be a non-empty 1-D array of τ in seconds, got shape {tau_values.shape}")
        with np.errstate(invalid="ignore"):
            m_float = np.round(tau_values * fs)
        keep = np.isfinite(m_float) & (m_float >= 1) & (m_float <= m_max)
        if not keep.all():
            warnings.warn(
                f"allan_deviation: dropped {int((~keep).sum())} of {tau_values.size} τ outside the usable range "
                f"{1 / fs:g}–{m_max / fs:g} s (m = 1..{m_max} for {n_samples} samples at {fs:g} Hz)",
                ImucharWarning,
                stacklevel=3,
            )
        if not keep.any():
            raise ImucharError(
                f"no τ in {tau_values.tolist()[:5]} fits a record of {n_samples} samples at {fs:g} Hz; "
                f"usable τ is {1 / fs:g}–{m_max / fs:g} s"
            )
        m = m_float[keep]
    m = np.unique(np.asarray(m, dtype=np.int64))
    m = m[(m >= 1) & (m <= m_max)]
    if not overlapping:
        m = m[n_samples // m - 1 >= 2]
        if m.size == 0:
            raise ImucharError(
                f"record too short for non-overlapping Allan deviation: {n_samples} samples, need at least 3"
            )
    return m


def _log_spaced(m_max: int, per_decade: int) -> np.ndarray:
    if m_max == 1:
        return np.array([1])
    count = int(math.ceil(per_decade * math.log10(m_max))) + 1
    return np.unique(np.round(np.logspace(0.0, math.log10(m_max), count)).astype(np.int64))


# --------------------------------------------------------------------------- kernels


def _avar_all(values: np.ndarray, ms: np.ndarray, n_samples: int, overlapping: bool, fused: bool, block_samples: int):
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
            _raise_nonfinite(values, "allan_deviation")
        if fused:
            _phase_fused(channel, mean, phase)
        else:
            _phase_in_samples(channel, mean, phase)
        if not math.isfinite(phase[-1]):
            _raise_nonfinite(values, "allan_deviation")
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
    import mmap
    import tempfile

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


# --------------------------------------------------------------------------- confidence


def _resolve_alpha(noise_model) -> int | None:
    """Greenhall α for a fixed noise model, or None for "auto"."""
    if isinstance(noise_model, str):
        if noise_model == "auto":
            return None
        if noise_model in NOISE_ALPHA:
            return NOISE_ALPHA[noise_model]
    elif isinstance(noise_model, (int, np.integer)) and not isinstance(noise_model, bool):
        if -2 <= int(noise_model) <= 2:
            return int(noise_model)
    raise ImucharError(
        f"noise_model={noise_model!r} is not known; use one of {sorted(NOISE_ALPHA)}, 'auto' or an int α in -2..2"
    )


def _auto_alpha(tau_s: np.ndarray, adev: np.ndarray) -> np.ndarray:
    """Noise exponent α per τ from the local log-log slope μ/2 of σ(τ): α = −μ − 1.

    The slope is the least-squares slope over ±0.35 decade of τ (at least the
    neighbours), which tames the scatter of single points. It tells white
    rate noise (α = 0), flicker (−1) and random walk (−2) apart. Steeper
    slopes (quantization, σ ∝ 1/τ) are taken as white rate noise too: the
    Allan slope cannot tell white from flicker phase noise (NIST SP 1065
    sec. 5.2.2), and α = 0 gives them fewer degrees of freedom than they have,
    i.e. wider, conservative bounds. Slopes above +½ (rate ramp) are taken as
    random walk, the steepest type the Allan EDF covers.
    """
    alpha = np.zeros(adev.shape, dtype=int)
    if tau_s.size < 2:
        return alpha
    log_tau = np.log10(tau_s)
    log_adev = np.log10(np.maximum(adev, np.finfo(float).tiny))
    n = tau_s.size
    for i in range(n):
        inside = np.flatnonzero(np.abs(log_tau - log_tau[i]) <= 0.35)
        lo, hi = min(inside[0], max(i - 1, 0)), max(inside[-1], min(i + 1, n - 1))
        x = log_tau[lo : hi + 1] - log_tau[lo : hi + 1].mean()
        y = log_adev[lo : hi + 1]
        slope = (x @ (y - y.mean(axis=0))) / (x @ x)
        mu = np.clip(np.round(2.0 * slope), -1, 1).astype(int)
        alpha[i] = -mu - 1
    return alpha


def _edf(alpha: int, m: int, n_phase: int, overlapping: bool) -> float:
    try:
        return float(allantools.edf_greenhall(alpha=alpha, d=2, m=int(m), N=int(n_phase), overlapping=overlapping))
    except NotImplementedError:
        # allantools lacks Greenhall's white-PM case for the last few τ (r ≤ 2); NIST SP 1065
        # Table 5's simple formula (Stein 1985) covers it, floored at one degree of freedom.
        simple = float(allantools.edf_simple(int(n_phase), int(m), alpha))
        return max(simple, 1.0) if math.isfinite(simple) else 1.0


def chi2_bounds(adev, edf, confidence: float):
    """χ² confidence bounds on a deviation (NIST SP 1065 eq. 45; as ``allantools.confidence_interval``).

    Parameters
    ----------
    adev : array_like
        Deviations σ, any unit.
    edf : array_like
        Equivalent degrees of freedom, broadcastable against ``adev``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (lower, upper) : tuple of numpy.ndarray
        Bounds in the unit of ``adev``: σ·√(edf/χ²_{1−p/2}) and σ·√(edf/χ²_{p/2}).
    """
    adev = np.asarray(adev, dtype=float)
    edf = np.asarray(edf, dtype=float)
    tail = min(abs(confidence), abs(confidence - 1.0)) / 2.0
    chi2_low = scipy.stats.chi2.ppf(tail, edf)
    chi2_high = scipy.stats.chi2.ppf(1.0 - tail, edf)
    return adev * np.sqrt(edf / chi2_high), adev * np.sqrt(edf / chi2_low)


# --------------------------------------------------------------------------- public API


def allan_deviation(
    rate,
    fs,
    *,
    taus="octave",
    confidence: float = 0.683,
    overlapping: bool = True,
    noise_model="white",
    engine: str = "auto",
    block_samples: int = BLOCK_SAMPLES,
) -> AllanResult:
    """Allan deviation of rate data, with χ² confidence bounds.

    Overlapping estimator, NIST SP 1065 eq. (11), on the phase
    ``x_k = (1/fs)·Σ_{j<k} (r_j − r̄)`` (k = 0..N):

    .. math::

        \\sigma^2(m\\tau_0) = \\frac{1}{2 (m\\tau_0)^2 (N+1-2m)}
            \\sum_{i=0}^{N-2m} (x_{i+2m} - 2x_{i+m} + x_i)^2

    which equals ``allantools.oadev(rate, rate=fs, data_type="freq", taus=...)``.
    With ``overlapping=False`` the sum runs over i = 0, m, 2m, ... (eq. 7,
    ``allantools.adev``).

    Parameters
    ----------
    rate : array_like
        Rate samples in any unit (deg/s, rad/s, m/s²): shape (N,) for one
        channel or (N, n_channels) with channels in columns. No NaN/inf.
    fs : float
        Uniform sampling rate, Hz (see :func:`uniform_rate` for jittered data).
    taus : {"octave", "decade", "dense"} or int or array_like, default "octave"
        τ grid, see :func:`averaging_factors`. The largest τ has N − 2m ≥ 1.
    confidence : float, default 0.683
        Two-sided confidence level of ``lower``/``upper`` (0.683 ≈ ±1σ).
    overlapping : bool, default True
        Overlapping (eq. 11) or plain non-overlapping (eq. 7) estimator.
    noise_model : str or int, default "white"
        Noise type for Greenhall's EDF: "white" (α = 0, white rate noise, the
        default), "flicker" (α = −1), "random_walk" (α = −2), "white_pm"
        (α = 2), "flicker_pm" (α = 1), an int α, or "auto" to pick α ∈ {0, −1,
        −2} per τ and channel from the local slope of σ(τ) (see
        ``_auto_alpha``). With a fixed model the EDF depends only on (m, N), so
        it is computed once per τ for all channels. Use "auto" when the bounds
        feed noise-term estimates: white-noise EDF overstates the confidence in
        the flicker and random-walk regions.
    engine : {"auto", "numba", "numpy"}, default "auto"
        Overlapping-sum kernel. "numba": one fused, compiled pass over the
        phase per block for all τ (no buffers); "numpy": cache-blocked numpy
        (three vector operations per sample and τ, block-sized buffers only).
        "auto" uses numba when it is installed. Both agree with allantools to
        rounding (~1e-15).
    block_samples : int, default 65536
        Cache block size of the numpy kernel (tuning only; the result does not
        depend on it beyond rounding).

    Returns
    -------
    AllanResult
        ``adev``, ``lower``, ``upper`` in the input unit; ``tau_s`` in s.

    Raises
    ------
    ImucharError
        Fewer than 3 samples, NaN/inf in a channel, fs ≤ 0, a shape that is not
        (N,) or (N, n_channels), or no τ in range.

    References
    ----------
    NIST SP 1065 eqs. (7), (11), (45); Greenhall & Riley (2003); IEEE Std 952 Annex C.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> result = allan_deviation(rng.standard_normal(20_000), 20.0)
    >>> bool(abs(result.adev[0] - 1.0) < 0.02)   # white noise: σ(τ0) = std
    True
    """
    fs = _check_fs(fs, "allan_deviation")
    if not (isinstance(confidence, (float, int)) and 0.0 < float(confidence) < 1.0):
        raise ImucharError(f"allan_deviation: confidence must be in (0, 1), got {confidence!r}")
    block_samples = int(block_samples)
    if block_samples < 16:
        raise ImucharError(f"allan_deviation: block_samples must be ≥ 16, got {block_samples}")
    alpha_fixed = _resolve_alpha(noise_model)
    if engine not in ("auto", "numba", "numpy"):
        raise ImucharError(f"allan_deviation: engine={engine!r} is not known; use 'auto', 'numba' or 'numpy'")
    if engine == "numba" and numba is None:
        raise ImucharError("allan_deviation: engine='numba' but numba is not installed; use engine='numpy'")
    fused = numba is not None and engine != "numpy"
    # Finiteness is checked through the mean and the phase end (a NaN/inf anywhere propagates to both),
    # which avoids a full-length boolean temporary on long records.
    values, one_d = _as_rate_matrix(rate, "allan_deviation", check_finite=False)
    n_samples, n_channels = values.shape
    if n_samples < 3:
        raise ImucharError(
            f"record too short for Allan deviation: {n_samples} samples, need at least 3 (N − 2m ≥ 1 at m = 1)"
        )
    ms = averaging_factors(n_samples, fs, taus, overlapping=overlapping)
    n_phase = n_samples + 1

    with progress.step(f"Allan deviation ({n_channels} channel(s), {ms.size} τ)", samples=n_samples * n_channels):
        avar, n_terms = _avar_all(values, ms, n_samples, overlapping, fused, block_samples)
    adev = np.sqrt(avar)
    tau_s = ms / fs

    if alpha_fixed is not None:
        edf_per_tau = np.array([_edf(alpha_fixed, m, n_phase, overlapping) for m in ms])
        edf = np.repeat(edf_per_tau[:, None], n_channels, axis=1)
        model_name = noise_model if isinstance(noise_model, str) else f"alpha={alpha_fixed}"
    else:
        alphas = _auto_alpha(tau_s, adev)
        cache: dict[tuple[int, int], float] = {}
        edf = np.empty_like(adev)
        for (j, column), alpha in np.ndenumerate(alphas):
            key = (int(ms[j]), int(alpha))
            if key not in cache:
                cache[key] = _edf(key[1], key[0], n_phase, overlapping)
            edf[j, column] = cache[key]
        model_name = "auto"
    lower, upper = chi2_bounds(adev, edf, float(confidence))

    if one_d:
        adev, lower, upper, edf = adev[:, 0], lower[:, 0], upper[:, 0], edf[:, 0]
    return AllanResult(
        tau_s=tau_s,
        adev=adev,
        lower=lower,
        upper=upper,
        n_terms=np.asarray(n_terms, dtype=np.int64),
        edf=edf,
        fs_hz=fs,
        confidence=float(confidence),
        overlapping=bool(overlapping),
        noise_model=model_name,
        m=ms,
    )


def _trapezoid_angle(times: np.ndarray, rate: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[0] = 0``, ``out[k] = Σ_{i<k} ½(r_i + r_{i+1})(t_{i+1} − t_i)``, a sequential sum computed in blocks.

    Each block's running sum starts from the previous block's last value, so
    the result is bit for bit ``numpy.cumsum`` of all the increments.
    """
    out[0] = 0.0
    carry = 0.0
    for a in range(0, times.size - 1, _CHECK_BLOCK):
        b = min(times.size - 1, a + _CHECK_BLOCK)
        increments = np.empty(b - a + 1)
        increments[0] = carry
        increments[1:] = 0.5 * (rate[a + 1:b + 1] + rate[a:b]) * (times[a + 1:b + 1] - times[a:b])
        np.cumsum(increments, out=increments)
        out[a + 1:b + 1] = increments[1:]
        carry = float(increments[-1])
    return out


def uniform_rate(time_s, rate, *, method: str = "resample", fs=None):
    """Put a jittered rate record on a uniform grid for Allan analysis.

    Allan variance assumes uniform sampling (τ = m/fs). A logger that polls
    several IMUs in one loop has jittered steps (51 ± 12 ms, say).

    * ``method="resample"`` (default): integrate the rate to an angle with the
      real timestamps (trapezoid rule), interpolate the angle linearly onto the
      uniform grid ``t_0 + k/fs``, and difference it back to a rate
      (``(θ_{k+1} − θ_k)·fs``). The integrated angle is conserved at every grid
      point, so drift over any window is right, and every sample sits at its
      true time. The price is a low-pass at the shortest τ: the trapezoid
      averages neighbouring samples and the interpolation shares input
      intervals between output samples. For white noise sampled at
      51 ± 12 ms, σ(τ) comes out at 0.42, 0.71, 0.91 and 0.99 of the truth at
      τ = 1, 2, 5 and 20 steps, so read noise terms at τ ≥ 1 s (as N is) and
      do not interpret the first few τ points of a resampled record.
    * ``method="index"``: keep the samples and treat them as equally spaced
      at ``fs``. Short-τ statistics of the samples are untouched, but each
      sample is weighted by the mean step instead of its own, so the integrated
      angle is wrong by Σ r_i (Δt_i − Δt̄) (zero mean for a still sensor, a real
      error while the rate is large) and τ is wrong by the accumulated jitter.
      If each sample is the mean rate over its own interval, the white-noise
      level also comes out high by about ½·(std Δt/mean Δt)² (3 % at
      51 ± 12 ms).

    Parameters
    ----------
    time_s : array_like
        Sample times, s, strictly increasing, shape (N,).
    rate : array_like
        Rates in any unit, shape (N,) or (N, n_channels).
    method : {"resample", "index"}
        See above.
    fs : float, optional
        Output rate, Hz. Default: the mean rate (N − 1)/(t_{N−1} − t_0). The
        mean (not the median) step keeps the sample count: the grid spans the
        record with N − 1 intervals, so no information is invented
        (upsampling correlates samples) or discarded (downsampling); with
        polling jitter the median step can differ from the mean by the size of
        the jitter.

    Returns
    -------
    (rate_uniform, fs_hz) : (numpy.ndarray, float)
        Rates on the uniform grid (same unit, same number of columns; N − 1
        samples for ``"resample"`` at the default fs, N for ``"index"``) and
        their sampling rate, Hz. For ``"index"`` the rates are the input
        itself (a view, possibly read-only, never a copy of a long record).
    """
    try:
        times = np.asarray(time_s, dtype=np.float64)
    except (TypeError, ValueError):
        raise ImucharError("uniform_rate: time_s is not numeric; pass sample times in seconds") from None
    if times.ndim != 1:
        raise ImucharError(f"uniform_rate: time_s must be 1-D, got shape {times.shape}")
    values, one_d = _as_rate_matrix(rate, "uniform_rate")
    if values.shape[0] != times.size:
        raise ImucharError(
            f"uniform_rate: time_s has {times.size} samples but rate has {values.shape[0]}; pass matching arrays"
        )
    if times.size < 3:
        raise ImucharError(f"uniform_rate: need at least 3 samples, got {times.size}")
    if not np.isfinite(times).all():
        bad = int(np.flatnonzero(~np.isfinite(times))[0])
        raise ImucharError(f"uniform_rate: time_s is NaN/inf at sample {bad}; drop or repair that timestamp")
    for start in range(0, times.size - 1, _CHECK_BLOCK):
        steps = np.diff(times[start:start + _CHECK_BLOCK + 1])
        if (steps <= 0).any():
            bad = start + int(np.flatnonzero(steps <= 0)[0]) + 1
            raise ImucharError(
                f"uniform_rate: time_s is not strictly increasing at sample {bad} "
                f"(t = {times[bad]!r} s after {times[bad - 1]!r} s); sort or de-duplicate timestamps first"
            )
    span = float(times[-1] - times[0])
    fs_out = (times.size - 1) / span if fs is None else _check_fs(fs, "uniform_rate")

    if method == "index":
        out = values  # the samples themselves (a view: a long record is not copied)
    elif method == "resample":
        # Intervals on the grid; the tiny slack keeps the last point when span·fs is an integer up to rounding.
        n_intervals = int(math.floor(span * fs_out * (1.0 + 1e-12)))
        if n_intervals < 2:
            raise ImucharError(
                f"uniform_rate: fs = {fs_out:g} Hz gives {n_intervals} intervals over {span:g} s; raise fs"
            )
        out = np.empty((n_intervals, values.shape[1]))
        angle = np.empty(times.size)
        for column in range(values.shape[1]):
            _trapezoid_angle(times, values[:, column], angle)
            # The grid a block at a time: the same points and the same interpolation as on the whole grid.
            for a in range(0, n_intervals, _CHECK_BLOCK):
                b = min(n_intervals, a + _CHECK_BLOCK)
                grid = times[0] + np.arange(a, b + 1) / fs_out
                if b == n_intervals:
                    grid[-1] = min(grid[-1], times[-1])
                out[a:b, column] = np.diff(np.interp(grid, times, angle)) * fs_out
        del angle
    else:
        raise ImucharError(f"uniform_rate: method={method!r} is not known; use 'resample' or 'index'")
    return (out[:, 0] if one_d else out), float(fs_out)
