"""Power-law noise generators calibrated to the IEEE Std 952 noise terms.

All generators are deterministic for a given :class:`numpy.random.Generator`
and return rate-like samples in the unit of the term they are given, so that
the Allan deviation of the output shows that term exactly:

* white rate noise of density ``N`` (unit/√s): σ(τ) = N/√τ;
* flicker (bias instability) ``B`` (unit): flat floor σ = √(2 ln 2/π)·B ≈ 0.6643·B;
* rate random walk ``K`` (unit/s/√s): σ(τ) = K·√(τ/3).

:func:`flicker_noise` filters the whole record in one FFT; for records too long
for that, :class:`FlickerStream` gives the same flicker (the same white noise
through an approximation of the same filter, within about 1 % in Allan
deviation) block by block in memory that does not grow with the record.

References
----------
.. [1] N. J. Kasdin and T. Walter, "Discrete simulation of power law noise",
   Proc. IEEE Frequency Control Symposium, 1992, pp. 274-283.
.. [2] IEEE Std 952-1997, Annex C, eq. (C.2) and Table C.1.
.. [3] M. S. Keshner, "1/f noise", Proc. IEEE 70(3), 1982, pp. 212-218 (1/f
   as a sum of relaxation processes with log-uniformly spaced time constants).
.. [4] N. J. Kasdin, "Discrete simulation of colored noise and stochastic
   processes and 1/f^α power law noise generation", Proc. IEEE 83(5), 1995,
   pp. 802-827, sec. IV (first-order filter banks as 1/f approximations).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
import scipy.signal

from imuchar_helpers.errors import ImucharError, positive_number


def kasdin_power_law(n: int, alpha: float, *, rng: np.random.Generator) -> np.ndarray:
    """Discrete power-law noise with a one-sided PSD ∝ 1/f**alpha, after Kasdin [1]_.

    Unit-variance white noise is filtered by the fractional-integration filter
    ``h_0 = 1``, ``h_k = h_{k-1}·(alpha/2 + k - 1)/k`` (a linear convolution,
    done by FFT). For sample period τ0 the one-sided PSD of the output is
    ``2 τ0 / (2 sin(π f τ0))**alpha``, i.e. ``2 τ0 / (2π f τ0)**alpha`` well below
    Nyquist.

    Parameters
    ----------
    n : int
        Number of samples.
    alpha : float
        Spectral exponent: 0 white, 1 flicker, 2 random walk.
    rng : numpy.random.Generator
        Source of the white input.

    Returns
    -------
    numpy.ndarray
        ``n`` dimensionless samples.
    """
    if n <= 0:
        return np.zeros(0)
    white = rng.standard_normal(n)
    if alpha == 0:
        return white
    k = np.arange(1, n)
    h = np.empty(n)
    h[0] = 1.0
    h[1:] = np.cumprod((alpha / 2.0 + k - 1.0) / k)
    nfft = scipy.fft.next_fast_len(2 * n - 1, real=True)  # linear, not circular, convolution
    out = scipy.fft.irfft(scipy.fft.rfft(white, nfft) * scipy.fft.rfft(h, nfft), nfft)
    return out[:n]


def white_noise(n: int, fs: float, density: float, *, rng: np.random.Generator) -> np.ndarray:
    """White rate noise with the angle-random-walk coefficient ``density``.

    Parameters
    ----------
    n : int
        Number of samples.
    fs : float
        Sampling rate, Hz.
    density : float
        N in unit·/√s (for a gyro in deg/s: deg/√s; ARW in deg/√h is 60·N).

    Returns
    -------
    numpy.ndarray
        Samples with standard deviation ``density·√fs``, in unit.

    Examples
    --------
    ARW 0.2 deg/√h (N = 0.2/60 deg/√s) at 20 Hz is a std of N·√20 ≈ 0.0149 deg/s:

    >>> x = white_noise(200_000, 20.0, 0.2 / 60, rng=np.random.default_rng(1))
    >>> round(float(x.std()), 4)
    0.0149
    """
    return density * np.sqrt(fs) * rng.standard_normal(n)


def flicker_noise(n: int, fs: float, bias_instability: float, *, rng: np.random.Generator) -> np.ndarray:
    """Flicker rate noise whose Allan floor is ``0.6643·bias_instability``.

    IEEE 952 writes the bias-instability PSD as S(f) = B²/(π f), one-sided,
    giving σ² = (2 ln 2/π)·B². Kasdin's α = 1 output has one-sided PSD
    1/(π f), so it is scaled by B.

    Parameters
    ----------
    n : int
        Number of samples.
    fs : float
        Sampling rate, Hz (the floor does not depend on it).
    bias_instability : float
        B, in the rate unit (deg/s for a gyro; deg/h is 3600·B).

    Returns
    -------
    numpy.ndarray
        Samples in the rate unit, with zero mean.
    """
    del fs  # the flicker level is rate-independent; kept for the common signature
    samples = bias_instability * kasdin_power_law(n, 1.0, rng=rng)
    return samples - samples.mean() if n else samples


def random_walk_noise(n: int, fs: float, rrw: float, *, rng: np.random.Generator) -> np.ndarray:
    """Rate random walk with coefficient ``rrw`` (K, unit/s/√s): σ(τ) = K·√(τ/3).

    Parameters
    ----------
    n : int
        Number of samples.
    fs : float
        Sampling rate, Hz.
    rrw : float
        K in unit/√s per second (deg/s/√s for a gyro; deg/h/√h is 216000·K).

    Returns
    -------
    numpy.ndarray
        The walk, starting at zero, in the rate unit.
    """
    steps = rrw / np.sqrt(fs) * rng.standard_normal(n)
    return np.cumsum(steps) - steps[0] if n else steps


def gauss_markov_noise(n: int, fs: float, sigma: float, tau_c: float, *, rng: np.random.Generator) -> np.ndarray:
    """First-order Gauss-Markov (exponentially correlated) rate noise, sampled exactly.

    The process has autocorrelation σ²·exp(−|t|/τc) and is stationary from
    the first sample: ``x_0 ~ N(0, σ²)``, ``x_k = φ x_{k−1} + σ√(1 − φ²)·w_k``
    with ``φ = exp(−1/(fs·τc))`` (the exact discretisation of the continuous
    process, Gelb 1974 sec. 3.8). Its Allan variance is
    ``(σ τc/τ)²·(2τ/τc − 3 + 4 e^{−τ/τc} − e^{−2τ/τc})`` (IEEE 952 Annex C.1.6,
    see :func:`imuchar_helpers.analysis.noise_model.gauss_markov_avar`).

    Parameters
    ----------
    n : int
        Number of samples.
    fs : float
        Sampling rate, Hz.
    sigma : float
        Stationary standard deviation, in the rate unit (deg/h is 3600·σ for deg/s).
    tau_c : float
        Correlation time τc, s.

    Returns
    -------
    numpy.ndarray
        ``n`` samples in the rate unit.
    """
    if n <= 0:
        return np.zeros(0)
    phi = float(np.exp(-1.0 / (fs * tau_c)))
    drive = sigma * np.sqrt(1.0 - phi * phi) * rng.standard_normal(n)
    drive[0] = sigma * rng.standard_normal()
    return scipy.signal.lfilter([1.0], [1.0, -phi], drive)


# --------------------------------------------------------------------------- streamed flicker for long records

#: Correlation times of the bank's exponential sections per decade.
FLICKER_SECTIONS_PER_DECADE = 3
#: Ratio of one coarse grid's step to the next finer one's (the grids are 16**q samples).
FLICKER_LEVEL_RATIO = 16
#: A section lives on the coarsest grid that still puts at least this many steps in its correlation time.
FLICKER_STEPS_PER_TAU = 64
#: Filters are cut where the slowest of their exponentials has decayed by exp(−40).
_FIR_DECAYS = 40.0
#: Fine samples per internal block (the coarsest grid's step); fixed, so the output never depends on how it is taken.
FLICKER_BLOCK = 1 << 20


def _kasdin_filter(length: int, alpha: float = 1.0) -> np.ndarray:
    """Kasdin's fractional-integration filter ``h_0 = 1``, ``h_k = h_{k−1}·(α/2 + k − 1)/k`` (first ``length`` taps)."""
    h = np.empty(length)
    h[0] = 1.0
    if length > 1:
        k = np.arange(1, length)
        h[1:] = np.cumprod((alpha / 2.0 + k - 1.0) / k)
    return h


def _upsample(coarse: np.ndarray, before: float) -> np.ndarray:
    """Linear interpolation onto a grid :data:`FLICKER_LEVEL_RATIO` times finer,
    whose every ratio-th point is a coarse one.

    Fine point ``s`` of coarse step ``i`` (s = 0..ratio−1) lies ``(s+1)/ratio`` of the way from coarse point
    ``i − 1`` (``before`` for the first) to coarse point ``i``.
    """
    previous = np.empty_like(coarse)
    previous[0] = before
    previous[1:] = coarse[:-1]
    weight = np.arange(1, FLICKER_LEVEL_RATIO + 1) / FLICKER_LEVEL_RATIO
    fine = (coarse - previous)[:, None] * weight[None, :]
    fine += previous[:, None]
    return fine.ravel()


class _BlockFilter:
    """A causal FIR filter applied to consecutive chunks of one fixed size (overlap-save), starting from rest."""

    def __init__(self, taps: np.ndarray, chunk: int):
        self.taps = np.asarray(taps, dtype=float)
        self.history = np.zeros(self.taps.size - 1)
        self.fft = self.taps.size > 64 and chunk > 64
        if self.fft:
            self.nfft = scipy.fft.next_fast_len(int(chunk) + self.taps.size - 1, real=True)
            self.spectrum = scipy.fft.rfft(self.taps, self.nfft)

    def apply(self, x: np.ndarray) -> np.ndarray:
        full = np.concatenate([self.history, x])
        if self.fft:
            y = scipy.fft.irfft(scipy.fft.rfft(full, self.nfft) * self.spectrum,
                                self.nfft)[self.taps.size - 1:full.size]
        else:
            y = np.convolve(full, self.taps, mode="valid")
        if self.history.size:
            self.history = full[full.size - self.history.size:]
        return y


class FlickerStream:
    """Flicker (bias-instability) noise produced block by block, for records too long for one FFT.

    :func:`flicker_noise` filters the whole record's white noise with Kasdin's
    fractional integrator ``h_k ≈ k^(−½)/√π`` [1]_ in one FFT, which needs
    several full-length arrays. This stream draws the *same* white noise, in
    fixed blocks of :data:`FLICKER_BLOCK` samples, and applies an approximation
    of the same filter that needs memory independent of the record length:

    * **lags below** ``L0 = 40·c₁`` samples (``c₁ = 64·16 = 1024``): the exact
      Kasdin taps, minus what the sections below contribute there, as one FIR
      filter (overlap-save FFT convolution on each block);
    * **longer lags**: the heavy tail ``k^(−½)/√π`` as a sum of exponentials
      with log-uniformly spaced correlation times ``c_j = c₁·10^(j/3)``
      samples and weights ``a_j = ln(10^(1/3))/(π √c_j)``: the classic
      representation of 1/f noise as a superposition of relaxation processes
      (Keshner [3]_; Kasdin [4]_ sec. IV). The weights follow from
      ``∫ e^(−k/c) c^(−½) d ln c = √π k^(−½)``; the sum's ripple at three
      sections per decade is about 1e-5 of the filter.
    * **multirate**: a section with correlation time ``c`` is run on the
      coarsest grid of step ``D = 16^q ≤ c/64`` samples, driven by the sums of
      the white noise over each step (the same noise, so the terms stay
      correlated as in one filter), filtered there by ``Σ a_j g_j e^(−kD/c_j)``
      (``g_j`` the mean of ``e^(−s/c_j)`` over a step, the in-step gain) and
      interpolated linearly back to the samples. The work per sample is one
      FFT-convolution tap block, one white draw and one interpolation per
      grid, whatever the record's length.

    Like Kasdin's generator the filter starts from rest (no noise before the
    first sample), so the two agree in distribution, not only in their
    spectrum; the sections extend to ``c = 10⁴·n`` so the tail is complete
    over the record.

    Approximation error, measured (``tests/analysis/test_noise_stream.py``
    pins it): the same white noise through both generators, 2²¹ samples, 8
    seeds. The outputs differ by 2.6–3.2 % rms of their std. The Allan
    deviation of the stream, averaged over the seeds, is 0.989–1.003 of
    Kasdin's at every octave τ from τ0 to the record / 8 (single seeds
    0.989–1.010; the −1.1 % is at τ0…4τ0, where the finest grid's
    interpolation still shows). Against the IEEE 952 floor 0.6643·B the
    stream's mean is 0.976–1.076 from 4τ0 to the record / 8 and Kasdin's own
    0.975–1.075: the spread is the seeds' scatter at long τ, common to both;
    at τ0 both discrete generators sit above the floor (1.19 and 1.20).

    Parameters
    ----------
    fs : float
        Sampling rate, Hz (flicker is rate-independent; kept for the signature).
    bias_instability : float
        B, in the rate unit (Allan floor 0.6643·B).
    n_samples : int
        The record's length, samples: sets the longest section and the coarse
        filters' lengths (the stream may be read past it).
    rng : numpy.random.Generator
        Source of the white noise (drawn in the order :func:`flicker_noise` draws it).
    """

    def __init__(self, fs: float, bias_instability: float, n_samples: int, *, rng: np.random.Generator,
                 block: int = FLICKER_BLOCK):
        positive_number(fs, "fs")
        self.scale = float(bias_instability)
        if not (math.isfinite(self.scale) and self.scale >= 0):
            raise ImucharError(f"bias_instability must be zero or positive, got {bias_instability!r}")
        n_samples = int(n_samples)
        if n_samples < 1:
            raise ImucharError(f"n_samples must be at least 1, got {n_samples}")
        self.block = int(block)
        ratio = FLICKER_LEVEL_RATIO
        if self.block < ratio or self.block & (self.block - 1):
            raise ImucharError(f"block must be a power of two ≥ {ratio}, got {block}")
        self._rng = rng
        first = float(FLICKER_STEPS_PER_TAU * ratio)
        r = 10.0 ** (1.0 / FLICKER_SECTIONS_PER_DECADE)
        count = int(math.floor(math.log(1e6 * max(n_samples, first) / first) / math.log(r))) + 1
        c = first * r ** np.arange(count)
        a = math.log(r) / (math.pi * np.sqrt(c))
        self._fine_taps = int(math.ceil(_FIR_DECAYS * first))
        taps = np.arange(self._fine_taps, dtype=float)
        # level 0: Kasdin's taps minus the sections' share of the same lags (the sections carry the rest)
        self._h0 = _kasdin_filter(self._fine_taps) - np.exp(-taps[:, None] / c[None, :]) @ a
        top = max(1, int(round(math.log(self.block, ratio))))
        level = np.clip(np.floor(np.log(c / FLICKER_STEPS_PER_TAU) / math.log(ratio) + 1e-9).astype(int), 1, top)
        filters = []
        for q in range(1, int(level.max()) + 1):
            step = ratio**q
            mine = level == q
            cj, aj = c[mine], a[mine]
            length = max(ratio + 1, min(int(math.ceil(_FIR_DECAYS * cj.max() / step)) if cj.size else 0,
                                        n_samples // step + 2))
            gain = -np.expm1(-step / cj) / (step * -np.expm1(-1.0 / cj))  # mean of e^(−s/c) over s = 0..D−1
            filters.append(np.exp(-np.arange(length, dtype=float)[:, None] * step / cj[None, :]) @ (aj * gain))
        # A grid's response to a sample inside its step ramps in over that step (linear interpolation from the
        # point before); the mean shortfall over the sample's position is added to the next finer grid's taps,
        # and the finest grid's to the exact filter, so the response is right on average at every lag.
        for q in range(len(filters), 0, -1):
            step, finer = ratio**q, ratio ** (q - 1)
            lags = np.arange(ratio, dtype=float) * finer + (finer - 1) / 2.0 if q > 1 else np.arange(ratio, dtype=float)
            ramp = ((step - lags - 1.0) * (step + lags) / (2.0 * step) + lags + 1.0) / step  # mean of min(1, (r+k+1)/D)
            shortfall = filters[q - 1][0] * (1.0 - ramp)
            if q > 1:
                filters[q - 2][:ratio] += shortfall
            else:
                self._h0[:ratio] += shortfall
        self._fir0 = _BlockFilter(self._h0, self.block)
        self._levels = [_BlockFilter(h, self.block // ratio ** (q + 1)) for q, h in enumerate(filters)]
        self._last = np.zeros(len(filters) + 2)  # each grid's last interpolated value (its own and the coarser grids')
        self._buffer = np.zeros(0)

    def _next_block(self) -> np.ndarray:
        white = self._rng.standard_normal(self.block)
        drives = [white]
        for _ in self._levels:  # sums of the white noise over each coarse step, each grid from the next finer one
            drives.append(drives[-1].reshape(-1, FLICKER_LEVEL_RATIO).sum(axis=1))
        # From the coarsest grid down: each grid's points are points of the next finer grid, so interpolating the
        # running sum one grid at a time gives the piecewise-linear function of interpolating every grid to the samples.
        total = np.zeros(0)
        for q in range(len(self._levels), 0, -1):
            coarse = self._levels[q - 1].apply(drives[q])
            if total.size:
                coarse += _upsample(total, self._last[q + 1])
                self._last[q + 1] = total[-1]
            total = coarse
        out = self._fir0.apply(white)
        if total.size:
            out += _upsample(total, self._last[1])
            self._last[1] = total[-1]
        return out

    def take(self, count: int) -> np.ndarray:
        """The next ``count`` samples (in the rate unit); the same samples however the record is split."""
        count = int(count)
        parts, have = [self._buffer], self._buffer.size
        while have < count:
            block = self._next_block()
            parts.append(block)
            have += block.size
        joined = np.concatenate(parts) if len(parts) > 1 else self._buffer
        self._buffer = joined[count:]
        return self.scale * joined[:count]


def flicker_noise_streamed(n: int, fs: float, bias_instability: float, *, rng: np.random.Generator,
                           block: int = FLICKER_BLOCK) -> np.ndarray:
    """:func:`flicker_noise` through :class:`FlickerStream` (record mean removed), as one array,
    for tests and comparisons.
    """
    if n <= 0:
        return np.zeros(0)
    samples = FlickerStream(fs, bias_instability, n, rng=rng, block=block).take(n)
    return samples - samples.mean()
