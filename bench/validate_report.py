"""End-to-end check of the published noise terms: known records through the real build.

Seeded synthetic six-channel static records (one IMU, 5 h at 100 Hz by
default) whose terms are known (gyro: white noise N, flicker B, rate random
walk K of 20, 25 and 30 deg/h/√h on x, y and z; accelerometer: velocity
random walk and flicker) are written as CSV with a layout and a manifest,
built by ``python -m imuchar_helpers.pipeline report`` (what ``make report``
runs; chapter 02 only), and the *published* values are read back from each
run's ``metrics.json`` through :func:`imuchar_helpers.metrics.read_metrics`:
ARW, VRW, bias instability and rate random walk with their bounds, against
the truth. This checks the whole path a user's number takes (CSV reader, unit
conversion, the Allan chapter's options, the selected model, the metrics
contract), where ``validate_noise_model.py`` checks the estimator alone.
Six records by default: the checks are shares of axes, and on the nine gyro
axes of three records a share of 90 % would allow no miss at all, where the
estimator alone keeps K within 35 % in 98 % of such axes.

Usage::

    python bench/validate_report.py [--records 6] [--hours 5] [--fs 100] [--work DIR] [--keep]

Exit status 1 when a check fails (N and VRW within 5 % on every axis; B
within 15 %, K resolved and within 35 %, each on at least 90 % of axes; the
stated bounds hold the truth for at least half of all published terms), or
when a build fails.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imuchar_helpers.analysis.noise import flicker_noise, random_walk_noise, white_noise
from imuchar_helpers.metrics import read_metrics
from imuchar_helpers.units import AXES, DEG_S_RT_S_TO_DEG_H_RT_H
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2 as G

ROOT = Path(__file__).resolve().parents[1]
DEG_H = 1.0 / 3600.0

sys.path.insert(0, str(ROOT / "tests"))
from helpers import imu_layout  # noqa: E402  (the tests' layout text, shared)

LAYOUT = imu_layout(name="known6", description="synthetic six-channel static IMU with known noise terms",
                    time_column="t_s", time_unit="s", gyro_unit="deg/s", accel_unit="m/s^2")


@dataclass(frozen=True)
class Truth:
    """The known terms of every axis, in the units ``metrics.json`` publishes them."""

    arw_deg_rt_hr: float = 0.15
    bias_instability_deg_hr: float = 5.0
    rrw_deg_hr_rt_hr: tuple = (20.0, 25.0, 30.0)
    vrw_m_s_rt_hr: float = 0.05
    accel_bias_instability_mg: float = 0.05


def write_record(path: Path, hours: float, fs: float, seed: int, truth: Truth = Truth()) -> int:
    """One static record with the terms of ``truth`` as CSV; returns the row count."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    n = int(round(hours * 3600 * fs))
    columns = {"t_s": np.arange(n) / fs}
    for i, axis in enumerate(AXES):
        rng = np.random.default_rng([20261215, seed, i])
        rate = white_noise(n, fs, truth.arw_deg_rt_hr / 60.0, rng=rng)
        rate += flicker_noise(n, fs, truth.bias_instability_deg_hr * DEG_H, rng=rng)
        rate += random_walk_noise(n, fs, truth.rrw_deg_hr_rt_hr[i] / DEG_S_RT_S_TO_DEG_H_RT_H, rng=rng)
        columns[f"g{axis}"] = rate + 0.01 * (i + 1)
    for i, axis in enumerate(AXES):
        rng = np.random.default_rng([20261215, seed, 10 + i])
        accel = white_noise(n, fs, truth.vrw_m_s_rt_hr / 60.0, rng=rng)
        accel += flicker_noise(n, fs, truth.accel_bias_instability_mg * 1e-3 * G, rng=rng)
        columns[f"a{axis}"] = accel + (G if axis == "z" else 0.0)
    table = pa.table({name: pa.array(values) for name, values in columns.items()})
    pacsv.write_csv(table, str(path))
    return n


def manifest_text(records: list[tuple[str, Path]]) -> str:
    lines = []
    for run_id, csv in records:
        lines += ["[[runs]]", f'id = "{run_id}"', f'title = "Known-terms record {run_id} (SYNTHETIC)"',
                  f'csv = "{csv.name}"', 'layout = "known6.toml"', 'kind = "static"', 'devices = ["imu"]',
                  "synthetic = true", 'chapters = ["02_allan_variance"]', ""]
    return "\n".join(lines)


def build(manifest: Path, out: Path, jobs: int) -> tuple[int, str]:
    env = dict(os.environ, MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1", JUPYTER_PLATFORM_DIRS="1",
               MAKEFLAGS=f"-j{jobs}")
    env.pop("IMUCHAR_CACHE", None)
    command = [sys.executable, "-m", "imuchar_helpers.pipeline", "report", "--runs", str(manifest), "--out", str(out)]
    process = subprocess.run(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return process.returncode, process.stdout


#: (sensor, metrics key, truth attribute, relative tolerance, must be resolved)
CHECKS = (
    ("gyro", "arw_deg_rt_hr", "arw_deg_rt_hr", 0.05),
    ("gyro", "bias_instability_deg_hr", "bias_instability_deg_hr", 0.15),
    ("gyro", "rrw_deg_hr_rt_hr", "rrw_deg_hr_rt_hr", 0.35),
    ("accel", "vrw_m_s_rt_hr", "vrw_m_s_rt_hr", 0.05),
    ("accel", "bias_instability_mg", "accel_bias_instability_mg", 0.15),
)


def published(metrics_path: Path, truth: Truth = Truth()) -> list[dict]:
    """One row per sensor, axis and term: the published value, its bounds, the truth and the verdicts."""
    metrics = read_metrics(metrics_path)
    rows = []
    for sensor, key, attribute, tolerance in CHECKS:
        for i, axis in enumerate(AXES):
            true = getattr(truth, attribute)
            true = true[i] if isinstance(true, tuple) else true
            term = metrics.devices["imu"][sensor][axis].terms[key]
            value, lower, upper = term.value, term.lower, term.upper
            resolved = value is not None
            within = resolved and abs(value / true - 1.0) <= tolerance
            held = resolved and lower is not None and upper is not None and lower <= true <= upper
            rows.append({"sensor": sensor, "axis": axis, "key": key, "truth": true, "value": value, "lower": lower,
                         "upper": upper, "tolerance": tolerance, "within": within, "bounds_hold": held})
    return rows


def verdicts(rows: list[dict]) -> dict[str, tuple[float, float]]:
    """Share of axes meeting each check, with the share it must reach."""
    def share(keys):
        chosen = [r["within"] for r in rows if r["key"] in keys]
        return float(np.mean(chosen)) if chosen else math.nan

    return {
        "N (ARW) and VRW within 5 %": (share({"arw_deg_rt_hr", "vrw_m_s_rt_hr"}), 1.0),
        "B within 15 %": (share({"bias_instability_deg_hr", "bias_instability_mg"}), 0.9),
        "K resolved and within 35 %": (share({"rrw_deg_hr_rt_hr"}), 0.9),
        "bounds hold the truth": (float(np.mean([r["bounds_hold"] for r in rows])), 0.5),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=6,
                        help="records (runs) to build (default 6: 18 gyro axes, so that a 90 %% share allows one miss)")
    parser.add_argument("--hours", type=float, default=5.0, help="record length, h (default 5)")
    parser.add_argument("--fs", type=float, default=100.0, help="sampling rate, Hz (default 100)")
    parser.add_argument("--jobs", type=int, default=2, help="make -j (default 2)")
    parser.add_argument("--work", type=Path, default=None, help="folder for records and reports (default: a temp dir)")
    parser.add_argument("--keep", action="store_true", help="keep the records and reports")
    args = parser.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="imuchar-validate-report-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        (work / "known6.toml").write_text(LAYOUT, encoding="utf-8")
        records = []
        for seed in range(args.records):
            csv = work / f"known{seed}.csv"
            write_record(csv, args.hours, args.fs, seed)
            records.append((f"known-{seed}", csv))
        manifest = work / "runs.toml"
        manifest.write_text(manifest_text(records), encoding="utf-8")
        start = time.perf_counter()
        code, log = build(manifest, work / "reports", args.jobs)
        print(f"built {len(records)} run(s) of {args.hours:g} h at {args.fs:g} Hz in {time.perf_counter() - start:.0f} "
              "s")
        if code != 0:
            print(log[-3000:])
            print("MISSED: the build failed")
            return 1
        rows = []
        print(f"{'run':10} {'sensor':6} {'axis':4} {'term':24} {'truth':>9} {'published [68 % bounds]':>32}  ok")
        for run_id, _ in records:
            for row in published(work / "reports" / run_id / "metrics.json"):
                rows.append(row)
                shown = ("not resolved" if row["value"] is None else
                         f"{row['value']:.4g} [{row['lower']:.4g}, {row['upper']:.4g}]")
                print(f"{run_id:10} {row['sensor']:6} {row['axis']:4} {row['key']:24} {row['truth']:>9.4g} {shown:>32} "
                      f" {'yes' if row['within'] else 'NO'}{'' if row['bounds_hold'] else ' (bounds miss)'}")
        failures = []
        for name, (value, floor) in verdicts(rows).items():
            print(f"{name}: {value:.0%} of axes (target ≥ {floor:.0%})")
            if not value >= floor:
                failures.append(name)
        for failure in failures:
            print("MISSED: " + failure)
        return 1 if failures else 0
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
