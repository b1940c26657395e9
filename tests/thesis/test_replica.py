"""The SYNTHETIC replica: deterministic, in the testbed layout, calibrated to the thesis's tables."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.analysis.timing import timing_diagnostics
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.thesis import replica
from imuchar_helpers.thesis.published import published

from conftest import ROOT

LAYOUT = ROOT / "data/layouts/testbed36.toml"


@pytest.fixture(scope="module")
def sine_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("replica") / "sine.csv"
    plan = replica.generate_vibration(path, "sine", seed=7)
    return path, plan


def test_static_replica_matches_table1_and_timing():
    path = ROOT / "data/replica/static.csv"
    if not path.is_file():
        pytest.skip("run `make data` first")
    run = read_run(path, load_layout(LAYOUT))
    assert run.channels.shape[1] == 12
    table = bias_std_table(run.channels)
    t1 = published()["table1"]
    for device in ("epson", "sbg"):
        for sensor in ("gyro", "accel"):
            for i, axis in enumerate("xyz"):
                row = table.loc[(device, sensor, axis)]
                # Rounding to the file's written precision is the only departure from the calibration.
                assert row["bias"] == pytest.approx(t1[device][sensor]["mean"][i], abs=2e-6)
                assert row["std"] == pytest.approx(t1[device][sensor]["std"][i], rel=1e-4)
    timing = timing_diagnostics(run.time_s)
    assert timing.duration_s == pytest.approx(5 * 3600, abs=0.2)
    assert timing.step_mean_s == pytest.approx(0.051, abs=5e-4)
    assert timing.step_std_s == pytest.approx(0.012, abs=5e-4)


def test_vibration_replica_is_deterministic_and_calibrated(sine_file, tmp_path):
    path, plan = sine_file
    again = tmp_path / "again.csv"
    replica.generate_vibration(again, "sine", seed=7)
    assert hashlib.sha256(path.read_bytes()).digest() == hashlib.sha256(again.read_bytes()).digest()
    raw = np.loadtxt(path, delimiter=",", max_rows=3)
    assert raw.shape[1] == 36
    run = read_run(path, load_layout(LAYOUT))
    t3 = published()["table3"]
    gyro = run.values("epson", "gyro")
    for j, seg in enumerate(plan):
        mask = (run.time_s >= seg.start_s) & (run.time_s < seg.end_s)
        assert mask.sum() > 7000
        assert gyro[mask, 0].std(ddof=1) == pytest.approx(t3["epson"]["std"][0][j], rel=1e-3)
        assert gyro[mask, 1].mean() == pytest.approx(t3["epson"]["mean"][1][j], abs=2e-6)
    # The vibrated accelerometer axis is loud during the runs and quiet between them.
    accel_x = run.values("epson", "accel")[:, 0]
    inside = np.any([(run.time_s >= s.start_s) & (run.time_s < s.end_s) for s in plan], axis=0)
    assert accel_x[inside].std() > 20 * accel_x[~inside].std()
    assert [round(s.end_s - s.start_s) for s in plan] == [408, 408, 408]
