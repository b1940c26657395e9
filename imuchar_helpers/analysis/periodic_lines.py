"""Periodic lines in a static record: narrow spectral peaks that no IEEE 952 noise term makes.

A static IMU on a bench often sees a periodic disturbance: a building or table mode, a pump, a fan, the mains.
In the Allan deviation such a line of frequency f makes a hump near τ ≈ 0.37/f and ripples after it
(IEEE Std 952-1997, Annex C, "sinusoidal noise"); a noise model without it bends its white, flicker and
Gauss-Markov terms to follow the hump. The lines are found here in the spectrum, where they are plain, and the
noise model then carries each one as a term of known frequency and fitted power
(:func:`imuchar_helpers.analysis.noise_model.fit_selected_model`, ``lines=``).

Detection: a Welch PSD (Hann, 50 % overlap) of the whole record with at least ``MIN_SEGMENTS`` segments; each
bin's density against the median of its neighbours (``BASELINE_HALF_WIDTH`` bins each side, the line's own
``LINE_HALF_WIDTH`` bins left out). Where there is no line, a bin over its baseline is χ²_ν/ν with Welch's
ν (about 1.9 per segment for Hann at 50 % overlap); a line is a local maximum whose ratio passes that test at a
family-wise level ``FALSE_ALARM`` over all bins searched (Bonferroni), and is at least ``MIN_RATIO`` (so that a
spectrum whose spread is wider than χ², a real record's, does not make lines of its own). Its power is the
excess over the baseline summed over the line's bins (Parseval: the Hann main lobe holds it), its frequency the
excess-weighted centre of those bins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.stats

from imuchar_helpers.analysis.spectra import welch_psd
from imuchar_helpers.errors import ImucharError, positive_rate

#: Fewest Welch segments for a search (fewer: the bins' spread hides all but the strongest lines; none is sought).
MIN_SEGMENTS = 16
#: Longest Welch segment, samples (2¹⁶: a bin of 1.5 mHz at 100 Hz).
MAX_NPERSEG = 2**16
#: Bins each side of a bin whose median is its baseline.
BASELINE_HALF_WIDTH = 25
#: Bins each side of a line's peak that hold its power (the Hann main lobe is ±2 bins wide).
LINE_HALF_WIDTH = 3
#: Family-wise false-alarm probability of the search over all bins of one channel.
FALSE_ALARM = 1e-3
#: Smallest ratio of a line's peak bin to its baseline.
MIN_RATIO = 4.0
#: At most this many lines per channel (the strongest by power).
MAX_LINES = 3


@dataclass(frozen=True)
class PeriodicLine:
    """One periodic line: its frequency (Hz), its power (the rate's unit², a sinusoid's amplitude²/2) and its peak.

    ``ratio`` is the peak bin's density over its baseline; ``p_value`` the chance of so high a bin somewhere in the
    band searched if there were no line (Bonferroni over the bins).
    """

    freq_hz: float
    power: float
    ratio: float
    p_value: float

    @property
    def amplitude(self) -> float:
        """The amplitude of the sinusoid of the same power, in the rate's unit: √(2P)."""
        return math.sqrt(2.0 * self.power)


def _nperseg(n: int) -> int | None:
    """The Welch segment length: the power of two nearest below n/32 (at least ``MIN_SEGMENTS`` segments)."""
    if n < 32 * 64:
        return None
    return int(min(MAX_NPERSEG, 2 ** int(math.floor(math.log2(n / 32.0)))))


def find_periodic_lines(rate, fs: float) -> tuple[PeriodicLine, ...]:
    """The periodic lines of one channel's rate (see the module docstring), strongest first.

    Parameters
    ----------
    rate : array_like
        One channel's uniformly sampled rate (any unit), 1-D.
    fs : float
        Its sampling rate, Hz.

    Returns
    -------
    tuple of PeriodicLine
        At most ``MAX_LINES``; empty for a record too short for ``MIN_SEGMENTS`` segments.

    Raises
    ------
    ImucharError
        For a rate that is not 1-D or not finite, or a bad ``fs``.
    """
    fs = positive_rate(fs, "find_periodic_lines", "sampling rate fs")
    x = np.asarray(rate, dtype=float)
    if x.ndim != 1:
        raise ImucharError(f"find_periodic_lines: the rate has {x.ndim} dimensions; pass one channel")
    nperseg = _nperseg(x.size)
    if nperseg is None or np.ptp(x) == 0:
        return ()
    spectrum = welch_psd(x, fs, nperseg=nperseg)
    psd, df = spectrum.psd, spectrum.resolution_hz
    segments = 2 * x.size // nperseg - 1
    nu = 1.89 * segments  # Welch's EDF for Hann at 50 % overlap (Percival and Walden 1993, eq. 292b)
    footprint = np.ones(2 * BASELINE_HALF_WIDTH + 1, dtype=bool)
    footprint[BASELINE_HALF_WIDTH - LINE_HALF_WIDTH: BASELINE_HALF_WIDTH + LINE_HALF_WIDTH + 1] = False
    baseline = scipy.ndimage.median_filter(psd, footprint=footprint, mode="nearest")
    lo, hi = BASELINE_HALF_WIDTH + LINE_HALF_WIDTH, psd.size - BASELINE_HALF_WIDTH - LINE_HALF_WIDTH
    if hi <= lo:
        return ()
    ratio = np.where(baseline > 0, psd / np.maximum(baseline, np.finfo(float).tiny), 0.0)
    threshold = max(MIN_RATIO, float(scipy.stats.chi2.isf(FALSE_ALARM / (hi - lo), nu)) / nu)
    found = []
    for i in range(lo, hi):
        window = ratio[i - LINE_HALF_WIDTH: i + LINE_HALF_WIDTH + 1]
        if ratio[i] < threshold or ratio[i] < window.max():
            continue
        sl = slice(i - LINE_HALF_WIDTH, i + LINE_HALF_WIDTH + 1)
        excess = np.maximum(psd[sl] - baseline[sl], 0.0)
        power = float(excess.sum() * df)
        freq = float(np.sum(excess * spectrum.freq_hz[sl]) / excess.sum())
        p_value = min(1.0, float(scipy.stats.chi2.sf(ratio[i] * nu, nu)) * (hi - lo))
        found.append(PeriodicLine(freq, power, float(ratio[i]), p_value))
    found.sort(key=lambda line: -line.power)
    return tuple(found[:MAX_LINES])
