"""Any number of axes: a sensor maps one to three columns, a device carries a gyro, an accelerometer or both."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis.quality import check_not_constant, unit_warnings
from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run

from conftest import write_simple_csv


def _layout(tmp_path, devices: str, name: str = "l.toml"):
    path = tmp_path / name
    path.write_text('[layout]\nheader = true\n[time]\ncolumn = "t_ms"\nunit = "ms"\n' + devices)
    return load_layout(path)


def test_axes_default_by_count(tmp_path):
    layout = _layout(tmp_path, '[devices.a.gyro]\ncolumns = ["a1"]\nunit = "rad/s"\n'
                               '[devices.b.gyro]\ncolumns = ["b1", "b2"]\nunit = "rad/s"\n'
                               '[devices.c.gyro]\ncolumns = ["c1", "c2", "c3"]\nunit = "rad/s"\n')
    assert layout.devices["a"]["gyro"].axes == ("x",)
    assert layout.devices["b"]["gyro"].axes == ("x", "y")
    assert layout.devices["c"]["gyro"].axes == ("x", "y", "z")


def test_single_axis_gyro_carries_only_its_axis(tmp_path):
    csv = tmp_path / "run.csv"
    cols = write_simple_csv(csv, n=100)
    layout = _layout(tmp_path, '[devices.fog.gyro]\ncolumns = ["gz"]\naxes = ["z"]\nunit = "rad/s"\n')
    run = read_run(csv, layout)
    assert list(run.channels.columns) == [("fog", "gyro", "z")]
    assert run.channels.columns.names == ["device", "sensor", "axis"]
    assert run.sensors("fog") == ("gyro",)
    assert run.axes("fog", "gyro") == ("z",)
    assert run.values("fog", "gyro").shape == (100, 1)
    np.testing.assert_allclose(run.values("fog", "gyro")[:, 0], np.degrees(cols["gz"]), rtol=1e-15)
    table = bias_std_table(run.channels)
    assert list(table.index) == [("fog", "gyro", "z")]
    assert table.loc[("fog", "gyro", "z"), "bias"] == pytest.approx(np.degrees(cols["gz"]).mean(), rel=1e-12)


def test_axes_listed_out_of_order_come_back_in_x_y_z_order(tmp_path):
    csv = tmp_path / "run.csv"
    cols = write_simple_csv(csv, n=50)
    layout = _layout(tmp_path, '[devices.d.accel]\ncolumns = ["az", "ax"]\naxes = ["z", "x"]\nunit = "g"\n')
    assert layout.devices["d"]["accel"].axes == ("x", "z")
    assert layout.devices["d"]["accel"].columns == ("ax", "az")
    run = read_run(csv, layout)
    assert run.axes("d", "accel") == ("x", "z")
    np.testing.assert_allclose(run.values("d", "accel")[:, 1], cols["az"] * 9.80665, rtol=1e-15)


def test_gyro_only_accel_only_and_both(tmp_path):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=60)
    # Each column feeds one device: a column mapped twice is an error (tests/io/test_bad_input.py).
    layout = _layout(tmp_path, '[devices.g.gyro]\ncolumns = ["gx", "gy"]\nunit = "rad/s"\n'
                               '[devices.a.accel]\ncolumns = ["ax", "ay"]\nunit = "g"\n'
                               '[devices.both.gyro]\ncolumns = ["gz"]\naxes = ["z"]\nunit = "rad/s"\n'
                               '[devices.both.accel]\ncolumns = ["az"]\naxes = ["z"]\nunit = "g"\n')
    run = read_run(csv, layout)
    assert run.devices == ("g", "a", "both")
    assert run.sensors("g") == ("gyro",) and run.sensors("a") == ("accel",)
    assert run.sensors("both") == ("gyro", "accel")
    assert run.channels.shape == (60, 6)
    check_not_constant(run.channels, source="run.csv")
    # A single accelerometer axis cannot show |g|: no magnitude warning is made up for it.
    declared = {("a", "accel"): "g", ("both", "accel"): "g"}
    messages = unit_warnings(run.channels, run.sample_rate_hz, source="run.csv", static=True, declared=declared)
    assert not any("both accelerometer" in m for m in messages)
