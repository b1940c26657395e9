"""End to end: six short static runs of one lot, one unit noisier, built with `make report`; the fleet chapter
names it.

Twelve chapters (of gyros alone) and the fleet chapter take about 1.5 min on an idle 2-core machine (far longer when
the machine is shared), so the test is marked slow (and notebook, so `make test-fast` leaves it out).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.io.manifest import lot_slug

from conftest import ROOT, SIMPLE_LAYOUT

LOT = "BMI088 batch 3 (QA lot #7)"
UNITS = 6
NOISY = "sn-0004"
FS_HZ = 10.0
DURATION_S = 15 * 60.0  # chapter 2 needs 10 min (chapters/context.py MIN_DURATION_S)

def write_lot(folder) -> list[str]:
    """Seeded static records (gyro white + flicker noise, ARW 5 % apart from unit to unit); NOISY's ARW is 5x."""
    n = int(DURATION_S * FS_HZ)
    units = [f"sn-{i:04d}" for i in range(1, UNITS + 1)]
    gyro_only = textwrap.dedent(SIMPLE_LAYOUT).split("[devices.imu.accel]")[0]  # the lot is screened on its gyros
    (folder / "lot_unit.toml").write_text(gyro_only)  # time in ms, gyro in rad/s; the accel columns are not mapped
    entries = []
    for number, unit in enumerate(units):
        rng = np.random.default_rng([2026, number])
        arw_deg_rt_hr = 0.2 * np.exp(0.05 * rng.standard_normal()) * (5.0 if unit == NOISY else 1.0)
        columns = {"t_ms": 1000.0 * np.arange(n) / FS_HZ}
        for axis in "xyz":
            columns[f"g{axis}"] = np.radians(0.02 * rng.standard_normal() + white_noise(n, FS_HZ, arw_deg_rt_hr / 60.0,
                                                                                        rng=rng)
                                             + flicker_noise(n, FS_HZ, 6.0 / 3600.0, rng=rng))
        for axis, gravity in zip("xyz", (0.0, 0.0, 1.0)):
            columns[f"a{axis}"] = gravity + 0.002 * rng.standard_normal() + white_noise(n, FS_HZ, 0.004 / 60.0, rng=rng)
        pd.DataFrame(columns).to_csv(folder / f"{unit}.csv", index=False, float_format="%.9g")
        entries.append(textwrap.dedent(f"""
            [[runs]]
            id = "{unit}"
            title = "Lot unit {unit}, 15 min static (SYNTHETIC)"
            csv = "{unit}.csv"
            layout = "lot_unit.toml"
            kind = "static"
            chapters = ["01_static_bias", "02_allan_variance"]
            synthetic = true
            lot = {json.dumps(LOT)}
        """))
    (folder / "runs.toml").write_text("".join(entries))
    return units


@pytest.mark.slow
@pytest.mark.notebook
def test_a_lot_builds_and_names_the_noisy_unit(tmp_path):
    units = write_lot(tmp_path)
    out = tmp_path / "reports"
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    start = time.monotonic()
    result = subprocess.run(["make", "--no-print-directory", "-j2", "report", f"RUNS={tmp_path / 'runs.toml'}",
                             f"OUT={out}"],
                            cwd=ROOT, capture_output=True, text=True, env=env, timeout=1800)
    elapsed = time.monotonic() - start
    sys.stderr.write(f"make -j2 report of {UNITS} units: {elapsed:.0f} s\n")
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    assert f"{UNITS} run(s) built, 0 failed" in result.stdout and "1 lot(s) built, 0 failed" in result.stdout

    folder = out / "lots" / lot_slug(LOT)
    fleet = json.loads((folder / "fleet.json").read_text())
    assert fleet["lot"] == LOT and fleet["units"] == units and fleet["missing"] == []
    assert fleet["verdict"]["code"] == "review" and fleet["verdict"]["outliers"][0] == NOISY, fleet["verdict"]
    gyro = fleet["devices"]["imu"]["gyro"]
    for axis in "xyz":
        assert gyro[axis]["arw_deg_rt_hr"]["outliers"] == [NOISY]
        assert NOISY in gyro[axis]["arw_deg_rt_hr"]["outside_tolerance"]
        assert gyro[axis]["arw_deg_rt_hr"]["tolerance_interval"]["n"] == UNITS - 1
    page = (folder / "06_fleet.html").read_text()
    assert NOISY in page and "data:image/png;base64" in page
    index = (out / "index.html").read_text()
    assert f'href="lots/{lot_slug(LOT)}/06_fleet.html"' in index and "<b>review</b>" in index and NOISY in index

    # Nothing changed: a second make does no work.
    again = subprocess.run(["make", "--no-print-directory", "report", f"RUNS={tmp_path / 'runs.toml'}", f"OUT={out}"],
                           cwd=ROOT, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0 and "running" not in again.stderr, again.stderr[-2000:]
