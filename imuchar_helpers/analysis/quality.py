"""Data-quality checks on a run: dead or saturated channels, implausible units, spikes.

Decisions (documented in docs/errors.md, "When something goes wrong"):

* a **constant** channel is an error: it is a wrong column or a sensor that was off,
  and every later statistic of it would be meaningless;
* a **saturated** channel (many samples pinned at its extreme value) is a warning
  with the evidence: the statistics of that axis are biased low;
* a **unit that looks wrong** is a warning with the evidence, never a silent fix;
* **spikes** are counted per channel and reported; chapters that are sensitive to
  them (Allan variance) offer a documented robust option that replaces them;
* a **static run that moves** (a flight or handheld log) is found from its gyro and
  accelerometer by :mod:`imuchar_helpers.analysis.stillness` (one detector, in physical units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

import imuchar_helpers.progress as progress
from imuchar_helpers.analysis.windowed import BLOCK, block_mean_std, block_starts
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.units import (
    GYRO_UNITS_TO_DEG_S,
    PLAUSIBLE_ARW_DEG_RT_HR,
    PLAUSIBLE_GYRO_BIAS_DEG_S,
    SI_UNITS,
    STANDARD_GRAVITY_M_S2,
    gyro_unit_plausibility,
    white_noise_std,
)

#: A channel with at least this fraction of its samples at its own extreme value counts as saturated.
SATURATION_FRACTION = 0.01
#: Robust z-score (against the MAD of the first difference) above which a sample is a spike.
SPIKE_THRESHOLD = 10.0


@dataclass(frozen=True)
class SpikeReport:
    """Spikes of one channel: isolated samples far from their neighbours.

    ``indices`` are sample positions; ``threshold`` the robust z-score used and
    ``scale`` the robust scale of the first difference (channel unit).
    """

    channel: str
    indices: np.ndarray
    threshold: float
    scale: float

    @property
    def count(self) -> int:
        """The number of spikes."""
        return int(self.indices.size)

    def to_dict(self) -> dict:
        """The report as plain JSON types, with the first ten spike indices."""
        return {"channel": self.channel, "count": self.count, "threshold": self.threshold,
                "first_indices": [int(i) for i in self.indices[:10]]}


def check_not_constant(channels: pd.DataFrame, *, source: str) -> None:
    """Raise when a channel never changes (a wrong column, or a sensor that was off)."""
    for j, column in enumerate(channels.columns):
        x = channels.iloc[:, j].to_numpy()
        # in blocks, stopping at the first change: no full-length boolean temporary
        if all(np.all(x[s:s + BLOCK] == x[0]) for s in block_starts(x.size, BLOCK)):
            device, sensor, axis = column
            unit = SI_UNITS[sensor]
            raise ImucharError(
                f"{source}: {device} {sensor} {axis} is constant ({x[0]:.6g} {unit}) over all "
                f"{x.size} samples; check the layout's column map or that the sensor was on"
            )


def saturation_warnings(channels: pd.DataFrame, *, source: str) -> list[str]:
    """One line per channel with many samples pinned at its maximum or minimum."""
    messages = []
    for column in channels.columns:
        x = channels[column].to_numpy()
        for name, extreme in (("maximum", x.max()), ("minimum", x.min())):
            fraction = float(np.mean(x == extreme))
            if fraction >= SATURATION_FRACTION and x.size >= 100:
                device, sensor, axis = column
                messages.append(
                    f"{source}: {device} {sensor} {axis} sits at its {name} {extreme:.6g} in {100 * fraction:.1f} % of "
                    "samples (saturated or clipped); its statistics are biased"
                )
    return messages


def unit_warnings(channels: pd.DataFrame, sample_rate_hz: float, *, source: str, static: bool,
                  declared: dict) -> list[str]:
    """Warnings, with the evidence, where a declared unit looks wrong.

    On a static run an accelerometer's mean vector should have the magnitude of
    gravity; one of about 1 (or 0.1) means it is really in g (or m/s² declared
    as g). It is judged on three axes only: one or two cannot show |g|.

    A gyro's white-noise level (angle random walk 60·σ/√fs, deg/√h, with σ from the
    first differences so that slow motion does not inflate it) must lie in
    ``PLAUSIBLE_ARW_DEG_RT_HR`` and its |bias| under ``PLAUSIBLE_GYRO_BIAS_DEG_S``
    in the declared unit (:func:`imuchar_helpers.units.gyro_unit_plausibility`; the noise
    from at most ``BLOCK`` samples in the middle of the record, the bias from all of it).
    When they do not, and another unit makes both plausible, the warning names that unit with the
    numbers in both: rad/s and deg/s differ by 57.3×, deg/s and deg/h by 3600×.

    Parameters
    ----------
    declared : dict
        ``{(device, sensor): unit as written in the layout}``.
    """
    messages = []
    devices = dict.fromkeys(channels.columns.get_level_values(0))
    for device in devices:
        sensors = set(channels[device].columns.get_level_values(0))
        if static and "accel" in sensors and len(channels[device]["accel"].columns) == 3:
            magnitude = float(np.linalg.norm([block_mean_std(channels[device]["accel"][axis].to_numpy())[0]
                                              for axis in channels[device]["accel"].columns]))
            unit = declared.get((device, "accel"), "m/s^2")
            if not 0.5 * STANDARD_GRAVITY_M_S2 < magnitude < 1.5 * STANDARD_GRAVITY_M_S2:
                ratio = magnitude / STANDARD_GRAVITY_M_S2
                hint = ""
                if abs(ratio * STANDARD_GRAVITY_M_S2 - 1) < 0.2:
                    hint = "; the file looks like it is in g: set unit = \"g\""
                elif abs(ratio - STANDARD_GRAVITY_M_S2) < 2:
                    hint = "; the file looks like it is in m/s^2: set unit = \"m/s^2\""
                messages.append(
                    f"{source}: {device} accelerometer reads |g| = {magnitude:.4g} m/s^2 at rest with unit '{unit}' "
                    f"(gravity is {STANDARD_GRAVITY_M_S2} m/s^2){hint}"
                )
        if static and "gyro" in sensors:
            unit = declared.get((device, "gyro"), "deg/s")
            factor = GYRO_UNITS_TO_DEG_S.get(unit, 1.0)
            noise, bias = [], []
            for axis in channels[device]["gyro"].columns:  # streamed: block means, noise from a bounded middle stretch
                x = channels[device]["gyro"][axis].to_numpy()
                middle = slice(max(0, x.size // 2 - BLOCK // 2), x.size // 2 + BLOCK // 2)
                noise.append(float(white_noise_std(x[middle])[0]) / factor)
                bias.append(abs(block_mean_std(x)[0]) / factor)
            evidence = gyro_unit_plausibility(float(np.median(noise)), max(bias), sample_rate_hz)
            arw, bias, plausible = evidence.get(unit, evidence["deg/s"])
            if not plausible:
                low, high = PLAUSIBLE_ARW_DEG_RT_HR
                why = (f"noise {arw:.3g} deg/√h and |bias| {bias:.3g} deg/s with unit '{unit}' "
                       f"(plausible: {low}–{high} deg/√h and under {PLAUSIBLE_GYRO_BIAS_DEG_S:g} deg/s)")
                others = [u for u, (_, _, ok) in evidence.items() if ok and u != unit]
                if others:
                    other = others[0]
                    messages.append(f"{source}: {device} gyro unit looks wrong: {why}; in {other} they would be "
                                    f"{evidence[other][0]:.3g} deg/√h and {evidence[other][1]:.3g} deg/s; "
                                    f"if the file is in {other}, set unit = \"{other}\"")
                else:
                    messages.append(f"{source}: {device} gyro {why}, and no other unit makes them plausible; "
                                    "check the unit and that the run was static")
    return messages


def detect_spikes(x: np.ndarray, *, threshold: float = SPIKE_THRESHOLD, channel: str = "") -> SpikeReport:
    """Isolated outliers: samples whose jump from both neighbours exceeds ``threshold`` robust sigmas.

    The scale is 1.4826 × the median absolute first difference (a robust σ of
    the sample-to-sample change, insensitive to the spikes themselves). A spike
    is a sample that jumps away from its predecessor and back to its successor in
    opposite directions, each by more than ``threshold`` × scale; steps (real
    changes of level) are therefore not spikes.

    Parameters
    ----------
    x : numpy.ndarray
        One channel, any unit.
    threshold : float
        Robust z-score, default ``SPIKE_THRESHOLD`` (10: white Gaussian noise gives
        practically none, P ≈ 1e-23 per sample).

    Returns
    -------
    SpikeReport
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return SpikeReport(channel, np.zeros(0, dtype=int), threshold, 0.0)
    # One full-length temporary: the medians are taken in place (a median depends only on the values,
    # not their order), and the spike test reads x again in blocks.
    d = np.diff(x)
    centre = np.median(d, overwrite_input=True)
    np.subtract(d, centre, out=d)
    np.abs(d, out=d)
    scale = 1.4826 * float(np.median(d, overwrite_input=True))
    del d
    if scale == 0:
        scale = float(np.std(np.diff(x))) or 1.0
    limit = threshold * scale
    found = []
    for s in block_starts(x.size - 2, BLOCK):
        piece = x[s:s + BLOCK + 2]
        d = np.diff(piece)
        before, after = d[:-1], d[1:]
        spikes = (np.abs(before) > limit) & (np.abs(after) > limit) & (np.sign(before) != np.sign(after))
        found.append(np.flatnonzero(spikes) + 1 + s)
    return SpikeReport(channel, np.concatenate(found) if found else np.zeros(0, dtype=int), threshold, scale)


def despike(x: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """A copy of ``x`` with the samples at ``indices`` replaced by linear interpolation of their neighbours."""
    x = np.array(x, dtype=float, copy=True)
    if indices.size:
        good = np.ones(x.size, dtype=bool)
        good[indices] = False
        x[~good] = np.interp(np.flatnonzero(~good), np.flatnonzero(good), x[good])
    return x


def spike_table(channels: pd.DataFrame, *, threshold: float = SPIKE_THRESHOLD) -> pd.DataFrame:
    """Spike counts per channel, with the robust scale and where the first one is ("–" for none).

    >>> x = 0.01 * np.random.default_rng(0).standard_normal(100)
    >>> x[50] += 9.0
    >>> frame = pd.DataFrame({("d", "gyro", "x"): x, ("d", "gyro", "y"): np.zeros(100) + 0.01 * np.arange(100)})
    >>> spike_table(frame)["first at sample"].tolist()
    ['50', '–']
    """
    rows = []
    for column in channels.columns:
        with progress.step(f"spikes of {' '.join(column)}", samples=channels.shape[0]):
            report = detect_spikes(channels[column].to_numpy(), threshold=threshold, channel=" ".join(column))
        rows.append({"device": column[0], "sensor": column[1], "axis": column[2], "spikes": report.count,
                     "robust scale of step": report.scale,
                     "first at sample": str(int(report.indices[0])) if report.count else "–"})
    # "first at sample" is text: a sample number, or "–" where there is no spike (not None, nor a float NaN)
    return pd.DataFrame(rows).set_index(["device", "sensor", "axis"])


# --------------------------------------------------------------------------- outliers (the Allan chapter's robust
# option)

#: Robust z-score beyond which a sample is an outlier. Gaussian noise exceeds 10 σ with probability 1.5e-23 per
#: sample, so a day at 1 kHz (8.6e7 samples) holds none by chance: every sample beyond it is not that noise.
OUTLIER_THRESHOLD = 10.0
#: The centre the residuals are taken about: the median of each block of this many samples, linearly interpolated
#: between the blocks' centres (a running median that follows slow drift, at O(N) cost, and that a cluster of bad
#: samples cannot move; 1000 samples put its own noise at 1.25σ/√1000 ≈ 0.04σ).
OUTLIER_CENTRE_BLOCK = 1000
#: A run of at most this many consecutive samples beyond the threshold is isolated (a bad read, a bus error, a
#: heavy-tailed sample spread over a few outputs by the part's filter) and is replaced; a longer run is an excursion
#: of the level (a bump, a step, motion), which is counted and left in.
OUTLIER_MAX_RUN = 3
#: ... and whose neighbours on both sides are ordinary samples, within this share of the threshold of the centre
#: (5 σ): near a step of level the running median lags, and samples there cross the threshold on and off; they are
#: the step's, not outliers. Gaussian neighbours exceed 5 σ once in 1.7 million.
NEIGHBOUR_SHARE = 0.5


@dataclass(frozen=True)
class OutlierReport:
    """Samples of one channel beyond ``threshold`` robust σ of its running median.

    ``indices`` are the isolated ones (runs of at most ``max_run`` samples between two ordinary neighbours), the
    samples the robust option replaces; ``beyond`` counts every sample beyond the threshold, so ``beyond − count`` lie
    in longer
    excursions and are left in. ``scale`` is the robust σ (channel unit): 1.4826 × the median absolute
    residual about the running centre, or the residuals' standard deviation where that median is 0 (a channel
    quantized more coarsely than its noise), as ``scale_method`` says.
    """

    channel: str
    indices: np.ndarray
    beyond: int
    threshold: float
    scale: float
    scale_method: str
    centre_block: int
    max_run: int
    excursions: int

    @property
    def count(self) -> int:
        """The number of isolated spikes."""
        return int(self.indices.size)

    @property
    def left_in(self) -> int:
        """The number of samples beyond the threshold that lie in longer excursions (left in)."""
        return int(self.beyond - self.indices.size)

    def to_dict(self) -> dict:
        """The report as plain JSON types, with the first ten spike indices."""
        return {"channel": self.channel, "beyond": int(self.beyond), "isolated": self.count, "left_in": self.left_in,
                "excursions": int(self.excursions), "threshold_sigma": float(self.threshold),
                "robust_sigma": float(self.scale), "scale_method": self.scale_method,
                "first_indices": [int(i) for i in self.indices[:10]]}


def _running_centre(x: np.ndarray, block: int):
    """(centres, medians): the median of each ``block`` samples and the block's centre index, for ``np.interp``."""
    n = x.size
    starts = np.arange(0, n, block)
    medians = np.array([float(np.median(x[s:s + block])) for s in starts])
    centres = np.minimum(starts + block, n) - 1
    centres = 0.5 * (starts + centres)
    return centres, medians


def detect_outliers(x, *, threshold: float = OUTLIER_THRESHOLD, centre_block: int = OUTLIER_CENTRE_BLOCK,
                    max_run: int = OUTLIER_MAX_RUN, channel: str = "") -> OutlierReport:
    """Samples beyond ``threshold`` robust σ of the running median, and which of them are isolated.

    The residual of each sample is its distance from the running centre (the medians of consecutive
    ``centre_block``-sample blocks, linearly interpolated); the robust σ is 1.4826 × the median absolute
    residual (the standard deviation for Gaussian noise, moved by no outlier). A sample is beyond when its
    residual exceeds ``threshold`` σ; beyond samples in a run of at most ``max_run`` consecutive samples whose
    neighbours on both sides lie within :data:`NEIGHBOUR_SHARE` of the threshold are isolated (an ``excursion``
    otherwise: a bump, or the lag of the running median at a step of level). Unlike :func:`detect_spikes`, which
    compares the jump from both neighbours with the spread of
    the sample-to-sample change (√2 σ for white noise, so a heavy-tailed sample 10 σ from the level jumps by
    only about 7 of those), this looks at the value itself.

    Parameters
    ----------
    x : array_like
        One channel, any unit (a memory map is read in blocks).
    threshold : float
        Robust z-score, default :data:`OUTLIER_THRESHOLD` (10).
    centre_block : int
        Samples per block of the running median, default :data:`OUTLIER_CENTRE_BLOCK`.
    max_run : int
        Longest run of beyond samples that counts as isolated, default :data:`OUTLIER_MAX_RUN`.

    Returns
    -------
    OutlierReport
    """
    x = np.asarray(x)
    n = x.size
    if not threshold > 0 or centre_block < 1 or max_run < 1:
        raise ImucharError(f"detect_outliers: threshold must be > 0, centre_block and max_run ≥ 1 (got {threshold}, "
                           f"{centre_block}, {max_run})")
    empty = np.zeros(0, dtype=np.int64)
    if n < 3:
        return OutlierReport(channel, empty, 0, float(threshold), 0.0, "too short", int(centre_block), int(max_run), 0)
    centres, medians = _running_centre(x, int(centre_block))
    # one full-length temporary, |residual|, for the median (taken in place)
    r = np.empty(n)
    for s in block_starts(n, BLOCK):
        piece = np.asarray(x[s:s + BLOCK], dtype=float)
        r[s:s + piece.size] = np.abs(piece - np.interp(np.arange(s, s + piece.size), centres, medians))
    mean_square = float(np.dot(r, r)) / n
    scale = 1.4826 * float(np.median(r, overwrite_input=True))
    method = "1.4826 × median absolute residual"
    del r
    if scale == 0:
        scale = math.sqrt(mean_square)
        method = "standard deviation of the residuals (the median absolute residual is 0: a coarsely quantized channel)"
    if scale == 0:
        return OutlierReport(channel, empty, 0, float(threshold), 0.0, method, int(centre_block), int(max_run), 0)
    limit = threshold * scale
    found = []
    for s in block_starts(n, BLOCK):
        piece = np.asarray(x[s:s + BLOCK], dtype=float)
        residual = piece - np.interp(np.arange(s, s + piece.size), centres, medians)
        found.append(np.flatnonzero(np.abs(residual) > limit) + s)
    beyond = np.concatenate(found) if found else empty
    if beyond.size == 0:
        return OutlierReport(channel, empty, 0, float(threshold), float(scale), method, int(centre_block), int(max_run),
                             0)
    breaks = np.flatnonzero(np.diff(beyond) > 1) + 1
    run_start = np.concatenate([[0], breaks])
    run_length = np.diff(np.concatenate([run_start, [beyond.size]]))
    first, last = beyond[run_start], beyond[run_start + run_length - 1]
    quiet = np.ones(first.size, dtype=bool)
    for neighbour in (first - 1, last + 1):  # the samples that bridge the run must be ordinary ones
        inside = (neighbour >= 0) & (neighbour < n)
        at = neighbour[inside]
        residual = np.abs(np.asarray(x[at], dtype=float) - np.interp(at, centres, medians))
        quiet[inside] &= residual <= NEIGHBOUR_SHARE * limit
    keep = (run_length <= max_run) & quiet
    isolated = np.repeat(keep, run_length)
    return OutlierReport(channel, beyond[isolated].astype(np.int64), int(beyond.size), float(threshold), float(scale),
                         method, int(centre_block), int(max_run), int(np.count_nonzero(~keep)))


def replace_outliers(x, indices) -> np.ndarray:
    """A copy of ``x`` with the samples at ``indices`` (sorted; isolated runs) replaced by linear interpolation.

    Each run of consecutive indices is bridged by the straight line between the samples just before and just
    after it (the nearer one alone at either end of the record). No full-length index array is built.
    """
    out = np.array(x, dtype=float, copy=True)
    indices = np.asarray(indices, dtype=np.int64)
    if indices.size == 0:
        return out
    n = out.size
    breaks = np.flatnonzero(np.diff(indices) > 1) + 1
    starts = indices[np.concatenate([[0], breaks])]
    ends = indices[np.concatenate([breaks - 1, [indices.size - 1]])]
    left = np.repeat(starts - 1, np.diff(np.concatenate([[0], breaks, [indices.size]])))
    right = np.repeat(ends + 1, np.diff(np.concatenate([[0], breaks, [indices.size]])))
    left_ok, right_ok = left >= 0, right < n
    lv = out[np.where(left_ok, left, 0)]
    rv = out[np.where(right_ok, right, n - 1)]
    lv = np.where(left_ok, lv, rv)
    rv = np.where(right_ok, rv, lv)
    span = np.where(left_ok & right_ok, right - left, 1)
    weight = np.where(left_ok & right_ok, (indices - left) / span, 0.0)
    out[indices] = lv + (rv - lv) * weight
    return out
