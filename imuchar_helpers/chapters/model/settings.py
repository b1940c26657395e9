"""Chapter 5's settings: its Allan conventions, its seeds, the noise terms it judges, and the notebook's parameters.

The conventions themselves are in :mod:`imuchar_helpers.chapters.model`'s docstring.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from imuchar_helpers.analysis.allan import AllanResult, allan_deviation
from imuchar_helpers.analysis.noise_terms import fit_noise_model, slope_method
from imuchar_helpers.errors import ImucharError

#: Two-sided confidence of every Allan bound and noise-term bound in this chapter.
CONFIDENCE = 0.95
#: τ grid and EDF noise model of every Allan deviation in this chapter.
ADEV_TAUS = "octave"
ADEV_NOISE_MODEL = "auto"
#: The noise terms of the model: metrics key -> (IEEE 952 symbol, name, unit, GyroParams field).
TERMS = {
    "arw_deg_rt_hr": ("N", "ARW", "deg/√h", "arw_deg_rt_hr"),
    "bias_instability_deg_hr": ("B", "bias instability", "deg/h", "bias_instability_deg_hr"),
    "rrw_deg_hr_rt_hr": ("K", "RRW", "deg/h/√h", "rrw_deg_hr_rt_hr"),
}
ESTIMATORS = {"fit": fit_noise_model, "slope": slope_method}


def adev_of(rate, fs: float) -> AllanResult:
    """The chapter's one Allan-deviation call (settings in the module docstring)."""
    return allan_deviation(rate, fs, taus=ADEV_TAUS, noise_model=ADEV_NOISE_MODEL, confidence=CONFIDENCE)


def derived_seed(seed: int, device: str, source: str) -> int:
    """The seed of one (device, source) simulation, derived from the master seed.

    ``SeedSequence([seed, crc32(device), crc32(source)])``: independent streams
    for each device and source (or any other label, e.g. ``"terms"``), the
    same whatever the order of the devices.
    """
    key = [int(seed), zlib.crc32(device.encode("utf-8")), zlib.crc32(source.encode("utf-8"))]
    return int(np.random.SeedSequence(key).generate_state(1)[0])


SOURCES = ("datasheet", "measured")
ALLAN_METRICS = "02_allan_variance.json"
#: Every IEEE 952 term of the published model the measured set carries: metrics key -> (symbol, name, unit,
#: factor from the raw coefficient in deg/s units). The round trip judges the three of :data:`TERMS`.
MODEL_TERMS = {
    "quantization_deg": ("Q", "angle quantization", "deg", 1.0),
    "arw_deg_rt_hr": ("N", "ARW", "deg/√h", 60.0),
    "bias_instability_deg_hr": ("B", "bias instability", "deg/h", 3600.0),
    "rrw_deg_hr_rt_hr": ("K", "RRW", "deg/h/√h", 216000.0),
    "rate_ramp_deg_hr2": ("R", "rate ramp", "deg/h²", 3600.0**2),
}



@dataclass(frozen=True)
class ChapterSettings:
    """The chapter's parameters, resolved against the run.

    Attributes
    ----------
    devices : tuple of str
        Devices to simulate.
    duration_s : float
        Length of each simulated record, s.
    fs_hz : float
        Sampling rate of the simulations, Hz.
    seed : int
        Master seed; each simulation's own seed is :func:`derived_seed`.
    estimator : str
        Noise-term estimator of the round trip ("fit" or "slope").
    run_duration_s, run_fs_hz : float
        The run's length (samples / rate, s) and rate (Hz), for comparison (of its first device, on a run whose
        devices are on several clocks).
    device_clocks : tuple
        On a run whose devices are on several clocks (a bag's IMU topics): ``(device, duration_s, fs_hz,
        run_duration_s, run_fs_hz)`` per device, each simulated at its own record's length and rate where the
        notebook leaves them 0; empty otherwise (every device then at ``duration_s`` and ``fs_hz``).
    """

    devices: tuple
    duration_s: float
    fs_hz: float
    seed: int
    estimator: str
    run_duration_s: float
    run_fs_hz: float
    device_clocks: tuple = ()

    def for_device(self, device: str) -> tuple[float, float]:
        """(duration_s, fs_hz) of ``device``'s simulations."""
        for name, duration, fs, _, _ in self.device_clocks:
            if name == device:
                return duration, fs
        return self.duration_s, self.fs_hz

    def sentence(self) -> str:
        """One Markdown sentence naming what will be simulated."""
        if self.device_clocks:
            return " ".join(ChapterSettings((device,), duration, fs, self.seed, self.estimator, run_duration,
                                            run_fs).sentence()
                            for device, duration, fs, run_duration, run_fs in self.device_clocks)
        same = (
            "the run's own length and rate, so simulated and measured curves have the same τ range and the same "
            "confidence"
            if math.isclose(self.duration_s, self.run_duration_s, rel_tol=1e-9)
            and math.isclose(self.fs_hz, self.run_fs_hz, rel_tol=1e-9)
            else f"not the run's own {self.run_duration_s / 3600:.3g} h at {self.run_fs_hz:.4g} Hz, so the simulated "
            f"curves "
            f"span a different τ range and carry different bounds than the measured ones"
        )
        return (
            f"Simulating {', '.join(f'**{d}**' for d in self.devices)}: {self.duration_s / 3600:.3g} h records "
            f"({int(round(self.duration_s * self.fs_hz)):,} samples per axis) at {self.fs_hz:.4g} Hz, {same}. "
            f"Master seed {self.seed}; noise terms recovered with the **{self.estimator}** estimator; every bound "
            f"is two-sided at {100 * CONFIDENCE:.0f} %."
        )


def chapter_settings(data, devices: str, duration_s: float, fs_hz: float, seed: int, estimator: str) -> ChapterSettings:
    """Resolve the notebook's parameters against the run.

    Parameters
    ----------
    data : imuchar_helpers.io.reading.RunData
        The run.
    devices : str
        ``"all"`` or comma-separated device names of the run.
    duration_s : float
        Simulated length, s; 0 means the run's length (samples / rate).
    fs_hz : float
        Simulation rate, Hz; 0 means the run's rate.
    seed : int
        Non-negative master seed.
    estimator : {"fit", "slope"}
        Round-trip estimator.
    """
    available = tuple(d for d in data.devices if "gyro" in data.sensors(d))
    if not available:
        raise ImucharError(
            f"{data.source}: the run has no gyro (its devices carry accelerometers only), and chapter 05 simulates "
            "gyros; "
            "leave it out with the run's manifest key chapters = [\"01_static_bias\", \"02_allan_variance\"]"
        )
    if devices.strip().lower() == "all":
        chosen = available
    else:
        chosen = tuple(d.strip() for d in devices.split(",") if d.strip())
        unknown = [d for d in chosen if d not in available]
        if unknown or not chosen:
            raise ImucharError(
                f"devices={devices!r}: {', '.join(unknown) or 'no device named'} not among the run's gyros "
                f"({', '.join(available)}); pass 'all' or some of those names"
            )
    if estimator not in ESTIMATORS:
        raise ImucharError(f"estimator={estimator!r} is not known; use one of {', '.join(ESTIMATORS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ImucharError(f"seed={seed!r} must be a non-negative integer, e.g. 2015")
    if not (math.isfinite(duration_s) and duration_s >= 0) or not (math.isfinite(fs_hz) and fs_hz >= 0):
        raise ImucharError(f"duration_s={duration_s!r} and fs_hz={fs_hz!r} must be ≥ 0 (0 = the run's own value)")
    several = len(getattr(data, "parts", (data,))) > 1  # a run on several clocks: each device on its own
    clocks = tuple((device, *_simulated(data.data_for(device) if several else data, duration_s, fs_hz))
                   for device in chosen)
    _, duration, fs, run_duration, run_fs = clocks[0]
    return ChapterSettings(chosen, duration, fs, int(seed), estimator, run_duration, run_fs,
                           clocks if several else ())


def _simulated(own, duration_s: float, fs_hz: float) -> tuple[float, float, float, float]:
    """(duration, rate, the record's duration, its rate) of a simulation of a device of ``own``, checked."""
    run_fs = float(own.sample_rate_hz)
    run_duration = len(own) / run_fs
    fs = float(fs_hz) if fs_hz > 0 else run_fs
    duration = float(duration_s) if duration_s > 0 else run_duration
    if duration * fs < 1000:
        raise ImucharError(
            f"duration_s={duration:g} s at {fs:g} Hz gives {duration * fs:.0f} samples; simulate at least 1000 for an "
            "Allan curve"
        )
    return duration, fs, run_duration, run_fs
