"""Power spectral densities with units, band RMS and spectral-line finding.

Raw ``fft`` magnitudes, sometimes drawn as IMU "PSDs", carry no
unit and depend on the record length. Here every spectrum is a one-sided
power spectral *density* from Welch's method [1]_ (``scipy.signal.welch``,
``scaling="density"``), in signal-unit² per Hz: (deg/s)²/Hz for a gyro,
g²/Hz for an accelerometer in g. Its integral over frequency is the signal's
variance (Parseval), so the RMS in a band is

    x_rms = √(Σ_k PSD(f_k)·Δf),   f_k in the band,

the usual g_rms of vibration testing [2]_.

Welch's method assumes uniform sampling. IMU logs polled at a jittered ~20 Hz
are analysed with their mean rate ``fs``; nothing above ``fs/2`` is resolved,
and an excitation above it is either aliased or removed by the sensor's own
low-pass filter (see :func:`nyquist_hz`).

References
----------
.. [1] P. D. Welch, "The use of fast Fourier transform for the estimation of
   power spectra", IEEE Trans. Audio Electroacoust. 15(2), 1967, pp. 70-73.
.. [2] MIL-STD-810H, Method 514.8, Annex A (acceleration spectral density and
   overall g_rms as the square root of its area).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import signal

from imuchar_helpers.errors import ImucharError, positive_rate

_SIMPLE_UNIT_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_µ°")


def psd_unit(signal_unit: str) -> str:
    """The density unit of a signal measured in ``signal_unit``.

    ``"g"`` gives ``"g²/Hz"``, ``"deg/s"`` gives ``"(deg/s)²/Hz"``, ``""``
    (dimensionless) gives ``"1/Hz"``.

    Examples
    --------
    >>> psd_unit("g"), psd_unit("deg/s"), psd_unit("")
    ('g²/Hz', '(deg/s)²/Hz', '1/Hz')
    """
    unit = signal_unit.strip()
    if not unit:
        return "1/Hz"
    if set(unit) <= _SIMPLE_UNIT_CHARS:
        return f"{unit}²/Hz"
    return f"({unit})²/Hz"


def _split_unit(unit: str) -> tuple[str, str]:
    """(signal unit, PSD unit) from what the caller passed: either may be given."""
    unit = unit.strip()
    if unit.endswith("/Hz"):
        base = unit[: -len("/Hz")].rstrip("²2").strip()
        if base.startswith("(") and base.endswith(")"):
            base = base[1:-1]
        return base, unit
    return unit, psd_unit(unit)


@dataclass(frozen=True, eq=False)
class PsdResult:
    """A one-sided power spectral density.

    Attributes
    ----------
    freq_hz : numpy.ndarray
        Frequencies of the bins, Hz, from 0 to ``fs_hz/2``.
    psd : numpy.ndarray
        Density in :attr:`unit` (signal unit² per Hz); shape ``(n_freq,)`` for
        one signal, ``(n_freq, n_channels)`` for columns.
    unit : str
        The density unit, e.g. ``"g²/Hz"`` or ``"(deg/s)²/Hz"``.
    signal_unit : str
        The unit of the analysed signal (``"g"``, ``"deg/s"``); the unit of :func:`grms`.
    fs_hz : float
        Sampling rate used, Hz.
    nperseg : int
        Welch segment length, samples; the bin width is ``fs_hz/nperseg``.
    window : str
        The window, as passed to scipy.
    channels : tuple of str or None
        Column names for 2-D input from a DataFrame, else None.
    """

    freq_hz: np.ndarray
    psd: np.ndarray
    unit: str
    signal_unit: str
    fs_hz: float
    nperseg: int
    window: str
    channels: tuple[str, ...] | None = None

    @property
    def resolution_hz(self) -> float:
        """Bin width Δf, Hz."""
        return float(self.freq_hz[1] - self.freq_hz[0]) if self.freq_hz.size > 1 else float(self.fs_hz)

    @property
    def nyquist_hz(self) -> float:
        """Half the sampling rate, Hz: the highest frequency the spectrum resolves."""
        return nyquist_hz(self.fs_hz)

    def channel(self, name: str | int) -> "PsdResult":
        """The spectrum of one column, by name (DataFrame input) or position."""
        if self.psd.ndim == 1:
            raise ImucharError("PsdResult.channel: this spectrum has a single channel; use it directly")
        if isinstance(name, str):
            if self.channels is None or name not in self.channels:
                raise ImucharError(
                    f"PsdResult.channel: no channel {name!r}; the channels are {list(self.channels or [])}"
                )
            position = self.channels.index(name)
        else:
            position = int(name)
            if not 0 <= position < self.psd.shape[1]:
                raise ImucharError(
                    f"PsdResult.channel: position {position} is outside 0..{self.psd.shape[1] - 1}"
                )
        return PsdResult(
            self.freq_hz, self.psd[:, position], self.unit, self.signal_unit, self.fs_hz, self.nperseg, self.window
        )


def nyquist_hz(fs: float) -> float:
    """The Nyquist frequency ``fs/2``, Hz, for a sampling rate ``fs`` in Hz.

    Content above it is not resolved: at ~20 Hz polling, a
    2 Hz-2 kHz vibration shows up (if at all) folded into 0-10 Hz.

    Examples
    --------
    >>> nyquist_hz(19.6)
    9.8
    """
    fs = positive_rate(fs, "nyquist_hz", "sampling rate fs")
    return fs / 2.0


def default_nperseg(n: int) -> int:
    """Welch segment length used when none is given, samples.

    The power of two nearest below ``n/8`` (about 15 averages with 50 %
    overlap, a variance of roughly 1/15 of the mean per bin), but at least 256
    samples, and ``n`` for shorter records. scipy's own default of 256 gives a
    6 Hz bin at 1.65 kHz, too coarse for a 5 Hz drive.
    """
    if n <= 256:
        return int(n)
    return int(max(256, 2 ** int(np.floor(np.log2(n / 8.0)))))


def welch_psd(
    x, fs: float, *, nperseg: int | None = None, window="hann", detrend="constant", unit: str = ""
) -> PsdResult:
    """One-sided power spectral density by Welch's method.

    Parameters
    ----------
    x : array_like or pandas.DataFrame or pandas.Series
        The signal, in ``unit``; 2-D input is taken column by column.
    fs : float
        Sampling rate, Hz (the mean rate for jittered IMU logs).
    nperseg : int, optional
        Segment length, samples; default :func:`default_nperseg`. 50 % overlap.
    window : str or tuple, default "hann"
        Any window ``scipy.signal.get_window`` accepts. ``"boxcar"`` with
        ``nperseg = len(x)`` gives the periodogram, for which Parseval is exact.
    detrend : {"constant", "linear", False}, default "constant"
        Per-segment detrending, as in scipy.
    unit : str, default ""
        The signal unit (``"g"``, ``"deg/s"``, ``"m/s²"``); the density unit is
        derived from it (``"g²/Hz"``). A density unit ending in ``/Hz`` is
        accepted too.

    Returns
    -------
    PsdResult
        ``psd`` in ``unit``² per Hz at ``freq_hz`` from 0 to ``fs/2``.

    Raises
    ------
    ImucharError
        For non-finite or too-short data, a bad ``fs`` or ``nperseg``.
    """
    fs = positive_rate(fs, "welch_psd", "sampling rate fs")
    channels = None
    if isinstance(x, pd.DataFrame):
        channels = tuple(str(c) for c in x.columns)
    try:
        data = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ImucharError("welch_psd: x is not numeric; pass a 1-D array or a DataFrame of numbers") from None
    if data.ndim not in (1, 2):
        raise ImucharError(f"welch_psd: x has {data.ndim} dimensions; pass a 1-D signal or 2-D columns")
    n = data.shape[0]
    if n < 2:
        raise ImucharError(f"welch_psd: x holds {n} sample(s); a spectrum needs at least 2")
    if not np.all(np.isfinite(data)):
        raise ImucharError("welch_psd: x contains NaN or infinite values; drop or fill them before the PSD")
    if nperseg is None:
        nperseg = default_nperseg(n)
    else:
        try:
            nperseg = int(nperseg)
        except (TypeError, ValueError):
            raise ImucharError(f"welch_psd: nperseg={nperseg!r} is not an integer number of samples") from None
        if not 2 <= nperseg <= n:
            raise ImucharError(f"welch_psd: nperseg={nperseg} must lie in 2..{n} (the record length)")
    try:
        freq_hz, psd = signal.welch(
            data, fs=fs, window=window, nperseg=nperseg, detrend=detrend, scaling="density",
            return_onesided=True, axis=0,
        )
    except ValueError as exc:
        raise ImucharError(f"welch_psd: scipy rejected the options ({exc}); check window and detrend") from None
    signal_unit, density_unit = _split_unit(unit)
    return PsdResult(freq_hz, psd, density_unit, signal_unit, fs, nperseg, str(window), channels)


def _band(psd_result: PsdResult, fmin, fmax, where: str) -> np.ndarray:
    freq = psd_result.freq_hz
    lo = -np.inf if fmin is None else float(fmin)
    hi = np.inf if fmax is None else float(fmax)
    if lo >= hi:
        raise ImucharError(f"{where}: fmin={fmin} Hz is not below fmax={fmax} Hz; swap or widen the band")
    in_band = (freq >= lo) & (freq <= hi)
    if not in_band.any():
        raise ImucharError(
            f"{where}: no frequency bin lies in [{fmin}, {fmax}] Hz (bins span 0..{freq[-1]:.4g} Hz "
            f"at {psd_result.resolution_hz:.4g} Hz); widen the band or lengthen nperseg"
        )
    return in_band


def grms(psd_result: PsdResult, *, fmin: float | None = None, fmax: float | None = None):
    """RMS of the signal in a frequency band, √(Σ PSD·Δf), in the signal unit.

    The sum runs over the bins with ``fmin <= f <= fmax`` (all bins by
    default), each weighted by the bin width. For the boxcar periodogram this
    sum equals the variance of the mean-removed record exactly (Parseval);
    for Welch averages it equals it in expectation.

    Parameters
    ----------
    psd_result : PsdResult
        A spectrum from :func:`welch_psd`.
    fmin, fmax : float, optional
        Band edges, Hz.

    Returns
    -------
    float or numpy.ndarray
        RMS in ``psd_result.signal_unit`` (g_rms for an accelerometer in g);
        one value per channel for 2-D spectra.

    Examples
    --------
    White noise of 0.1 g standard deviation has 0.1 g_rms over the whole band:

    >>> x = 0.1 * np.random.default_rng(0).standard_normal(100_000)
    >>> round(grms(welch_psd(x, 1000.0, unit="g")), 3)
    0.1
    """
    in_band = _band(psd_result, fmin, fmax, "grms")
    area = np.sum(psd_result.psd[in_band], axis=0) * psd_result.resolution_hz
    rms = np.sqrt(area)
    return float(rms) if np.ndim(rms) == 0 else rms


@dataclass(frozen=True)
class Peak:
    """A spectral line.

    Attributes
    ----------
    freq_hz : float
        Line frequency, Hz, refined between bins by a parabola through the
        log-density of the peak bin and its neighbours (exact for a Gaussian
        main lobe, within a few hundredths of a bin for Hann).
    psd : float
        Density at the peak bin, in the spectrum's unit.
    bin_freq_hz : float
        Frequency of the peak bin itself, Hz.
    prominence_db : float
        Height above the surrounding floor, dB (scipy.signal.peak_prominences).
    """

    freq_hz: float
    psd: float
    bin_freq_hz: float
    prominence_db: float

    def to_dict(self) -> dict:
        """The peak as plain JSON types."""
        return {
            "freq_hz": float(self.freq_hz),
            "psd": float(self.psd),
            "bin_freq_hz": float(self.bin_freq_hz),
            "prominence_db": float(self.prominence_db),
        }


def peak_frequencies(
    psd_result: PsdResult,
    *,
    n: int = 5,
    fmin: float | None = None,
    fmax: float | None = None,
    min_prominence_db: float = 6.0,
    min_separation_hz: float | None = None,
) -> list[Peak]:
    """The strongest spectral lines, for harmonic and mains-line finding.

    Local maxima of 10·log10(PSD) that stand at least ``min_prominence_db``
    above their surroundings are kept, and the ``n`` with the highest density
    are returned, strongest first.

    Parameters
    ----------
    psd_result : PsdResult
        A one-channel spectrum (use :meth:`PsdResult.channel` for columns).
    n : int, default 5
        How many lines to return at most.
    fmin, fmax : float, optional
        Search band, Hz.
    min_prominence_db : float, default 6
        Minimum prominence, dB.
    min_separation_hz : float, optional
        Minimum distance between lines, Hz (default: two bins, so that a
        line's own side bins are not reported).

    Returns
    -------
    list of Peak
        Strongest first; fewer than ``n`` if fewer qualify.
    """
    if psd_result.psd.ndim != 1:
        raise ImucharError(
            "peak_frequencies: the spectrum has several channels; pick one with psd_result.channel(name)"
        )
    if int(n) < 1:
        raise ImucharError(f"peak_frequencies: n={n} must be at least 1")
    in_band = _band(psd_result, fmin, fmax, "peak_frequencies")
    df = psd_result.resolution_hz
    psd = psd_result.psd
    floor = np.max(psd) * 1e-30 if np.max(psd) > 0 else 1e-300
    level_db = 10.0 * np.log10(np.maximum(psd, floor))
    separation_bins = 2 if min_separation_hz is None else max(1, int(round(float(min_separation_hz) / df)))
    positions, props = signal.find_peaks(level_db, prominence=float(min_prominence_db), distance=separation_bins)
    keep = in_band[positions]
    positions, prominences = positions[keep], props["prominences"][keep]
    order = np.argsort(psd[positions])[::-1][: int(n)]
    peaks = []
    for position, prominence in zip(positions[order], prominences[order]):
        left, centre, right = np.log(np.maximum(psd[position - 1 : position + 2], floor))
        curvature = left - 2.0 * centre + right
        offset = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
        peaks.append(
            Peak(
                freq_hz=float(psd_result.freq_hz[position] + offset * df),
                psd=float(psd[position]),
                bin_freq_hz=float(psd_result.freq_hz[position]),
                prominence_db=float(prominence),
            )
        )
    return peaks
