"""A SYNTHETIC replica of the thesis's testbed recordings.

The thesis's raw CSVs are not public. This deterministic, seeded generator
writes three files in the testbed's 36-column layout so that every chapter can
run end to end on data shaped like the thesis's:

* ``static.csv``: 5 h still on a table;
* ``sine.csv``: three 408 s sine sweeps (2 Hz–2 kHz, log) at 1/8, 1/4 and 1/2 g_rms;
* ``random.csv``: three 300 s random runs at 0.67, 0.48 and 0.21 g_rms.

What is known and reproduced: column 1 is the time in ms, the Epson gyro is in
columns 3–5 in deg/s, the SBG gyro in columns 33–35 in rad/s, the steps are
51 ± 12 ms. Every other column is a RECONSTRUCTION (see
``data/layouts/testbed36.toml``).

How the noise is built, per channel (all documented as assumptions):

* gyros: flicker noise at the datasheet bias instability (Epson 6, SBG 8 deg/h),
  an assumed rate random walk, and a white filler scaled so that the channel's
  mean and std equal the thesis's Table 1 (static) or Tables 3/4 (per vibration
  run and for the quiescent stitch). For the Epson the filler is white rate noise;
  for the SBG it is white *angle* noise on top of the datasheet ARW of
  0.16 deg/√h, which is how a std four times the Epson's can coexist with a
  datasheet ARW below the Epson's;
* accelerometers: flicker plus a white filler scaled to Table 1; during a
  vibration run the x axis carries the excitation as the IMU would see it
  through its internal low-pass filter at ~20 Hz: an attenuated, aliased
  broadband component proportional to the run's g_rms, plus, for the sine
  sweep, the part of the sweep that lies below the filter's corner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from imuchar_helpers.analysis.noise import flicker_noise, random_walk_noise, white_noise
from imuchar_helpers.thesis.published import published
from imuchar_helpers.units import DEG_S_RT_S_TO_DEG_H_RT_H, STANDARD_GRAVITY_M_S2

N_COLUMNS = 36
STEP_MEAN_S = 0.051
STEP_STD_S = 0.012
STATIC_DURATION_S = 5 * 3600.0
#: Assumed rate random walk per device, deg/h/√h (not in the thesis; sized so the +½ region shows within 5 h).
ASSUMED_RRW_DEG_HR_RT_HR = {"epson": 6.0, "sbg": 10.0}
#: Datasheet bias instability, deg/h (thesis Table 2), used for the flicker component.
DATASHEET_BI_DEG_HR = {"epson": 6.0, "sbg": 8.0}
#: Datasheet ARW for the SBG, deg/√h: its white rate component; the rest of its std is white angle noise.
SBG_DATASHEET_ARW_DEG_RT_HR = 0.16
#: Assumed accelerometer bias instability, m/s².
ASSUMED_ACCEL_BI_M_S2 = {"epson": 2e-4, "sbg": 1e-3}
#: Assumed fraction of the table's g_rms that reaches the sampled accelerometer (internal low-pass, aliasing).
VIBRATION_COUPLING = {"epson": 0.04, "sbg": 0.06}
#: Assumed internal low-pass corner, Hz, that passes the low end of the sine sweep.
LOWPASS_CORNER_HZ = {"epson": 4.0, "sbg": 6.0}

SINE_LEVELS = (("1/8 g_rms", 0.125), ("1/4 g_rms", 0.25), ("1/2 g_rms", 0.5))
RANDOM_LEVELS = (("0.67 g_rms", 0.67), ("0.48 g_rms", 0.48), ("0.21 g_rms", 0.21))
SINE_RUN_S = 408.0
RANDOM_RUN_S = 300.0
#: Quiet stretches before, between and after the runs, s (shaped after the thesis's row ranges at 51 ms per row).
SINE_QUIET_S = (185.0, 278.0, 157.0, 120.0)
RANDOM_QUIET_S = (120.0, 258.0, 218.0, 120.0)
TIME_ORIGIN_MS = 73_512.0  # the logger's clock did not start at zero

# 1-based column numbers of the layout (reconstruction except time, Epson gyro, SBG gyro).
COL_TIME, COL_COUNTER = 1, 2
COL_EPSON_GYRO, COL_EPSON_ACCEL, COL_EPSON_TEMP = (3, 4, 5), (6, 7, 8), 9
COL_SBG_ACCEL, COL_SBG_GYRO, COL_SBG_TEMP = (30, 31, 32), (33, 34, 35), 27


@dataclass(frozen=True)
class TrueSegment:
    """Where the generator put a vibration run (s, in the file's clock)."""

    label: str
    level_grms: float
    start_s: float
    end_s: float


def sample_times(duration_s: float, rng: np.random.Generator) -> np.ndarray:
    """Jittered testbed timestamps, s: steps 51 ± 12 ms, whole milliseconds, from TIME_ORIGIN_MS."""
    n = int(duration_s / STEP_MEAN_S * 1.02) + 10
    steps_ms = np.clip(np.round(rng.normal(STEP_MEAN_S * 1e3, STEP_STD_S * 1e3, n)), 20, 150)
    time_ms = TIME_ORIGIN_MS + np.concatenate([[0.0], np.cumsum(steps_ms)])
    return time_ms[time_ms <= TIME_ORIGIN_MS + duration_s * 1e3] / 1e3


def _calibrate(signal: np.ndarray, mask: np.ndarray, mean: float, std: float) -> None:
    """Affine-map ``signal[mask]`` in place to exactly the given sample mean and std (ddof = 1)."""
    part = signal[mask]
    signal[mask] = (part - part.mean()) / part.std(ddof=1) * std + mean


def _gyro_base(device: str, n: int, fs: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(correlated part, unit white filler) of one gyro axis, deg/s."""
    correlated = flicker_noise(n, fs, DATASHEET_BI_DEG_HR[device] / 3600.0, rng=rng)
    correlated += random_walk_noise(n, fs, ASSUMED_RRW_DEG_HR_RT_HR[device] / DEG_S_RT_S_TO_DEG_H_RT_H, rng=rng)
    if device == "sbg":
        correlated += white_noise(n, fs, SBG_DATASHEET_ARW_DEG_RT_HR / 60.0, rng=rng)
        angle = rng.standard_normal(n + 1)
        filler = np.diff(angle)  # white angle noise, differenced to rate: blue, slope −1 on the ADEV
    else:
        filler = rng.standard_normal(n)
    return correlated, filler


def _scaled_sum(correlated: np.ndarray, filler: np.ndarray, mask: np.ndarray, target_std: float) -> np.ndarray:
    """Correlated + s·filler with s ≥ 0 chosen so the std over ``mask`` is ``target_std`` (when it can be)."""
    c, f = correlated[mask] - correlated[mask].mean(), filler[mask] - filler[mask].mean()
    a, b, q = f.var(), 2 * np.mean(c * f), c.var() - target_std**2 * (mask.sum() - 1) / mask.sum()
    disc = b * b - 4 * a * q
    scale = max((-b + math.sqrt(disc)) / (2 * a), 0.0) if disc > 0 else 0.0
    return correlated + scale * filler


def _accel_base(device: str, n: int, fs: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return flicker_noise(n, fs, ASSUMED_ACCEL_BI_M_S2[device], rng=rng), rng.standard_normal(n)


def _filler_columns(table: np.ndarray, time_s: np.ndarray, rng: np.random.Generator) -> None:
    """Plausible values for the reconstructed, unanalysed columns."""
    n = time_s.size
    table[:, COL_COUNTER - 1] = np.arange(n)
    table[:, COL_EPSON_TEMP - 1] = np.round(31.0 + 1.5 * (1 - np.exp(-(time_s - time_s[0]) / 1800.0))
                                            + 0.02 * rng.standard_normal(n), 3)
    table[:, 9:12] = np.round(2.5 + 0.002 * rng.standard_normal((n, 3)), 4)  # analog IMU gyro, V
    table[:, 12:15] = np.round(np.array([1.65, 1.65, 1.98]) + 0.003 * rng.standard_normal((n, 3)), 4)  # analog accel, V
    table[:, 15] = np.round(0.75 + 0.001 * rng.standard_normal(n), 4)  # analog temperature, V
    # SBG magnetometer, Gauss
    table[:, 16:19] = np.round(np.array([0.22, 0.05, -0.41]) + 0.002 * rng.standard_normal((n, 3)), 4)
    # SBG Euler angles, deg
    table[:, 19:22] = np.round(np.array([0.3, -0.6, 87.0]) + 0.01 * rng.standard_normal((n, 3)), 3)
    table[:, 22:26] = np.array([0.7185, 0.0013, -0.0043, 0.6955])  # SBG quaternion
    table[:, COL_SBG_TEMP - 1] = np.round(35.0 + 0.05 * rng.standard_normal(n), 2)
    table[:, 27] = 0x0F  # SBG status word
    table[:, 28] = 0  # Epson flags
    table[:, 35] = np.round((time_s - time_s[0]) * 1e6 + 1.0e6)  # SBG internal clock, µs


def _write(table: np.ndarray, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrow = pa.table({f"c{i + 1}": table[:, i] for i in range(N_COLUMNS)})
    tmp = path.with_name(path.name + ".tmp")
    pacsv.write_csv(arrow, tmp, write_options=pacsv.WriteOptions(include_header=False))
    tmp.replace(path)


def _store_imus(table, time_s, gyro, accel) -> None:
    """Put the calibrated channels into their columns, in the testbed's units."""
    table[:, COL_TIME - 1] = np.round(time_s * 1e3, 3)
    for i in range(3):
        table[:, COL_EPSON_GYRO[i] - 1] = np.round(gyro["epson"][:, i], 6)
        table[:, COL_EPSON_ACCEL[i] - 1] = np.round(accel["epson"][:, i] / STANDARD_GRAVITY_M_S2, 7)
        table[:, COL_SBG_GYRO[i] - 1] = np.round(np.deg2rad(gyro["sbg"][:, i]), 8)
        table[:, COL_SBG_ACCEL[i] - 1] = np.round(accel["sbg"][:, i], 6)


def generate_static(path: Path, *, seed: int = 2015) -> None:
    """Write the 5 h static replica, calibrated to Table 1."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
    time_s = sample_times(STATIC_DURATION_S, rng)
    n, fs = time_s.size, 1.0 / STEP_MEAN_S
    every = np.ones(n, dtype=bool)
    t1 = published()["table1"]
    gyro, accel = {}, {}
    for device in ("epson", "sbg"):
        gyro[device] = np.empty((n, 3))
        accel[device] = np.empty((n, 3))
        for i in range(3):
            correlated, filler = _gyro_base(device, n, fs, rng)
            gyro[device][:, i] = _scaled_sum(correlated, filler, every, t1[device]["gyro"]["std"][i])
            _calibrate(gyro[device][:, i], every, t1[device]["gyro"]["mean"][i], t1[device]["gyro"]["std"][i])
            correlated, filler = _accel_base(device, n, fs, rng)
            accel[device][:, i] = _scaled_sum(correlated, filler, every, t1[device]["accel"]["std"][i])
            _calibrate(accel[device][:, i], every, t1[device]["accel"]["mean"][i], t1[device]["accel"]["std"][i])
    table = np.zeros((n, N_COLUMNS))
    _filler_columns(table, time_s, rng)
    _store_imus(table, time_s, gyro, accel)
    _write(table, path)


def vibration_plan(kind: str) -> list[TrueSegment]:
    """Where the generator puts the runs of the ``"sine"`` or ``"random"`` file (s, file clock)."""
    levels, run_s, quiet = (SINE_LEVELS, SINE_RUN_S, SINE_QUIET_S) if kind == "sine" else (RANDOM_LEVELS, RANDOM_RUN_S,
                                                                                           RANDOM_QUIET_S)
    start = TIME_ORIGIN_MS / 1e3 + quiet[0]
    plan = []
    for (label, level), gap in zip(levels, quiet[1:]):
        plan.append(TrueSegment(label, level, start, start + run_s))
        start += run_s + gap
    return plan


def vibration_duration_s(kind: str) -> float:
    """The length of the ``"sine"`` or ``"random"`` replica, s: three runs and the quiet stretches."""
    run_s, quiet = (SINE_RUN_S, SINE_QUIET_S) if kind == "sine" else (RANDOM_RUN_S, RANDOM_QUIET_S)
    return 3 * run_s + sum(quiet)


def generate_vibration(path: Path, kind: str, *, seed: int = 2015) -> list[TrueSegment]:
    """Write the ``"sine"`` or ``"random"`` replica, calibrated to Table 3 or 4. Returns the true runs."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1 if kind == "sine" else 2]))
    time_s = sample_times(vibration_duration_s(kind), rng)
    n, fs = time_s.size, 1.0 / STEP_MEAN_S
    plan = vibration_plan(kind)
    runs = [(time_s >= seg.start_s) & (time_s < seg.end_s) for seg in plan]
    quiet = ~np.any(runs, axis=0)
    table_key = "table3" if kind == "sine" else "table4"
    pub = published()[table_key]
    t1 = published()["table1"]
    gyro, accel = {}, {}
    for device in ("epson", "sbg"):
        gyro[device] = np.empty((n, 3))
        accel[device] = np.empty((n, 3))
        std, mean = np.asarray(pub[device]["std"]), np.asarray(pub[device]["mean"])
        for i in range(3):
            correlated, filler = _gyro_base(device, n, fs, rng)
            signal = _scaled_sum(correlated, filler, quiet, std[i, 3])
            for j, mask in enumerate(runs + [quiet]):
                _calibrate(signal, mask, mean[i, j], std[i, j])
            gyro[device][:, i] = signal
            correlated, filler = _accel_base(device, n, fs, rng)
            signal = _scaled_sum(correlated, filler, quiet, t1[device]["accel"]["std"][i])
            _calibrate(signal, np.ones(n, dtype=bool), t1[device]["accel"]["mean"][i], t1[device]["accel"]["std"][i])
            if i == 0:
                for seg, mask in zip(plan, runs):
                    signal[mask] += _excitation(kind, device, seg, time_s[mask], rng)
            accel[device][:, i] = signal
    table = np.zeros((n, N_COLUMNS))
    _filler_columns(table, time_s, rng)
    _store_imus(table, time_s, gyro, accel)
    _write(table, path)
    return plan


def _excitation(kind: str, device: str, seg: TrueSegment, t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """What the sampled x accelerometer sees of one run, m/s²."""
    g_rms = seg.level_grms * STANDARD_GRAVITY_M_S2
    broadband = VIBRATION_COUPLING[device] * g_rms * rng.standard_normal(t.size)
    if kind != "sine":
        return broadband
    # Log sweep 2 Hz → 2 kHz over the run; the internal 2nd-order low-pass lets only its low end through.
    f0, f1, duration = 2.0, 2000.0, seg.end_s - seg.start_s
    rate = math.log(f1 / f0) / duration
    tau = t - seg.start_s
    phase = 2 * math.pi * f0 * (np.exp(rate * tau) - 1.0) / rate
    freq = f0 * np.exp(rate * tau)
    gain = 1.0 / np.sqrt(1.0 + (freq / LOWPASS_CORNER_HZ[device]) ** 4)
    return broadband + math.sqrt(2) * g_rms * gain * np.sin(phase)


def generate_all(folder: Path, *, seed: int = 2015) -> dict[str, list[TrueSegment]]:
    """Write static.csv, sine.csv and random.csv into ``folder``; return the true vibration runs."""
    folder = Path(folder)
    generate_static(folder / "static.csv", seed=seed)
    return {kind: generate_vibration(folder / f"{kind}.csv", kind, seed=seed) for kind in ("sine", "random")}


def main(argv: list[str] | None = None) -> int:
    """``python -m imuchar_helpers.thesis.replica FOLDER``: write the replica's recordings; the exit status."""
    import argparse

    parser = argparse.ArgumentParser(description="Write the SYNTHETIC replica of the thesis testbed recordings.")
    parser.add_argument("folder", type=Path, help="where to write static.csv, sine.csv and random.csv")
    parser.add_argument("--seed", type=int, default=2015)
    args = parser.parse_args(argv)
    plans = generate_all(args.folder, seed=args.seed)
    for kind, plan in plans.items():
        print(f"{kind}: " + "; ".join(f"{s.label} {s.start_s:.1f}–{s.end_s:.1f} s" for s in plan))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
