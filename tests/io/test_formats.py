"""The layout's format keys, the dispatch, and the Parquet and LVM readers through a layout."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.lvm import read_lvm
from imuchar_helpers.io.recording import read_recording

GYRO = '[devices.d.gyro]\ncolumns = ["a", "b", "c"]\nunit = "rad/s"\n'


@pytest.mark.parametrize("text, pattern", [
    ('[layout]\nformat = "rosbg"\n' + GYRO, r"format 'rosbg' is not a recording format; did you mean 'rosbag'\?"),
    ('[layout]\nformat = "csv"\ntopic = "/imu"\nsample_rate_hz = 1\n' + GYRO, r"topic is for rosbag and ulog layouts"),
    ('[layout]\nformat = "rosbag"\ninstance = 1\n' + GYRO, r"instance is for ulog layouts"),
    ('[layout]\nformat = "ulog"\ninstance = -1\n' + GYRO, r"instance must be a topic instance number"),
    ('[layout]\nformat = "rosbag"\ntopic = ""\n' + GYRO, r"topic must be a topic name"),
    ('[layout]\nformat = "rosbag"\n[time]\ncolumn = "t"\n' + GYRO, r"\[time\] column is not used by a rosbag "
                                                                   r"layout.*source = \"receive\""),
    ('[layout]\nformat = "rosbag"\n[time]\nsource = "recieve"\n' + GYRO, r"source 'recieve' is not a bag clock; did "
                                                                         r"you mean 'receive'\?"),
    ('[layout]\nformat = "rosbag"\n[time]\nsorce = "receive"\n' + GYRO, r"unknown key 'sorce' in \[time\]; did you "
                                                                        r"mean 'source'\?"),
    ('[layout]\nsample_rate_hz = 1\n[time]\ncolumn = 1\nunit = "s"\nsource = "receive"\n' + GYRO, r"source is for "
                                                                                                  r"rosbag layouts"),
    ('[layout]\nformat = "rosbag"\n[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "rad/s"\n',
     r"are message field paths such as \"angular_velocity.x\""),
    ('[layout]\nformat = "ulog"\n[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "rad/s"\n',
     r"such as \"gyro_rad\[0\]\""),
    ('[layout]\nformat = "lvm"\n[time]\ncolumn = 1\nunit = "s"\n' + GYRO,
     r"an lvm layout takes its time from the file"),
    ('[layout]\nformat = "parquet"\n' + GYRO, r"neither a \[time\] column nor \[layout\] sample_rate_hz"),
])
def test_format_keys_are_checked(tmp_path, text, pattern):
    path = tmp_path / "layout.toml"
    path.write_text(text)
    with pytest.raises(ImucharError, match=pattern) as info:
        load_layout(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_format_defaults(tmp_path):
    path = tmp_path / "l.toml"
    path.write_text('[layout]\nformat = "rosbag"\n' + GYRO)
    bag = load_layout(path)
    assert bag.format == "rosbag" and bag.time_source == "header" and bag.topic is None and bag.time_column is None
    path.write_text('[layout]\nformat = "ulog"\ninstance = 2\n' + GYRO)
    ulog = load_layout(path)
    assert (ulog.time_column, ulog.time_unit, ulog.instance, ulog.topic) == ("timestamp", "us", 2, None)
    path.write_text('[layout]\nsample_rate_hz = 5\n' + GYRO)
    assert load_layout(path).format == "csv"


def test_csv_goes_through_the_csv_reader(simple_run):
    csv, layout_path, cols = simple_run
    run = read_recording(csv, load_layout(layout_path))
    assert run.time_source == "time column" and not run.clocks
    np.testing.assert_allclose(run.values("imu", "gyro")[:, 0], np.degrees(cols["gx"]), rtol=1e-15)
    with pytest.raises(ImucharError, match=r"a folder, but the layout .* reads a CSV file"):
        read_recording(csv.parent, load_layout(layout_path))


def _parquet_layout(tmp_path, time='[time]\ncolumn = "t_ms"\nunit = "ms"\n'):
    path = tmp_path / "pq.toml"
    path.write_text('[layout]\nformat = "parquet"\n' + time + '[devices.imu.gyro]\ncolumns = ["gx", "gy", "gz"]\nunit '
                                                              '= "rad/s"\n'
                    '[devices.imu.accel]\ncolumns = [5, 6, 7]\nunit = "g"\n')
    return load_layout(path)


def test_parquet_matches_the_same_data_as_csv(tmp_path, simple_run):
    csv, layout_path, cols = simple_run
    path = tmp_path / "run.parquet"
    pq.write_table(pa.table({k: v for k, v in cols.items()}), path)
    from_parquet = read_recording(path, _parquet_layout(tmp_path))
    from_csv = read_recording(csv, load_layout(layout_path))
    np.testing.assert_array_equal(from_parquet.time_s, from_csv.time_s)
    np.testing.assert_allclose(from_parquet.channels.to_numpy(), from_csv.channels.to_numpy(), rtol=1e-15)
    assert from_parquet.sample_rate_hz == pytest.approx(from_csv.sample_rate_hz)


def test_parquet_timestamp_column_nulls_and_backwards_time(tmp_path, simple_run):
    _, _, cols = simple_run
    n = cols["t_ms"].size
    stamps = pa.array((cols["t_ms"] * 1e6).astype(np.int64), type=pa.timestamp("ns"))
    path = tmp_path / "ts.parquet"
    pq.write_table(pa.table({"t_ms": stamps, **{k: v for k, v in cols.items() if k != "t_ms"}}), path)
    run = read_recording(path, _parquet_layout(tmp_path))
    np.testing.assert_allclose(run.time_s, cols["t_ms"] / 1e3, rtol=1e-12)

    gx = pa.array([None] + list(cols["gx"][1:]), type=pa.float64())
    pq.write_table(pa.table({**{k: v for k, v in cols.items()}, "gx": gx}), path)
    with pytest.raises(ImucharError, match=r"column 'gx' \(imu gyro x\) has 1 empty value\(s\), the first in row 1"):
        read_recording(path, _parquet_layout(tmp_path))

    t = cols["t_ms"].copy()
    t[[10, 11]] = t[[11, 10]]
    pq.write_table(pa.table({**{k: v for k, v in cols.items()}, "t_ms": t}), path)
    with pytest.raises(ImucharError, match=r"time goes backwards at sample 12"):
        read_recording(path, _parquet_layout(tmp_path))

    run = read_recording(path, _parquet_layout(tmp_path, time="sample_rate_hz = 20.0\n"))
    assert (run.time_source == "sample_rate_hz (no time column)" and run.time_s[1] == pytest.approx(0.05)
            and len(run) == n)

    layout = _parquet_layout(tmp_path)
    gyro = dataclasses.replace(layout.devices["imu"]["gyro"], columns=("gxx", "gy", "gz"))
    with pytest.raises(ImucharError, match=r"column 'gxx' .* not in the table; did you mean 'gx'\?"):
        read_recording(path, dataclasses.replace(layout, devices={"imu": {"gyro": gyro}}))


LVM = """LabVIEW Measurement\t
Writer_Version\t2
Separator\tTab
Decimal_Separator\t.
X_Columns\tNo
***End_of_Header***\t

Channels\t3
Samples\t{n}\t{n}\t{n}
X0\t0\t0\t0
Delta_X\t1\t{dx}\t{dx}
***End_of_Header***\t
X_Value\ttime\trate\tacc\tComment
"""


def _lvm(tmp_path, n=200, step=0.01, header_dx=0.01):
    rng = np.random.default_rng(3)
    rate, acc = 0.5 + 0.01 * rng.standard_normal(n), 1.0 + 0.001 * rng.standard_normal(n)
    rows = "".join(f"\t{k * step:.6f}\t{rate[k]:.6f}\t{acc[k]:.6f}\n" for k in range(n))
    path = tmp_path / "rig.lvm"
    path.write_text(LVM.format(n=n, dx=header_dx) + rows)
    layout = tmp_path / "lvm.toml"
    layout.write_text('[layout]\nformat = "lvm"\n[devices.table.gyro]\ncolumns = ["rate"]\naxes = ["z"]\nunit = '
                      '"deg/s"\n[devices.table.accel]\ncolumns = [2]\naxes = ["z"]\nunit = "g"\n')
    return path, load_layout(layout)


def test_lvm_through_a_layout_single_axes_and_the_delta_t_check(tmp_path):
    path, layout = _lvm(tmp_path)
    record = read_lvm(path)
    run = read_recording(path, layout)
    assert run.axes("table", "gyro") == ("z",) and run.axes("table", "accel") == ("z",)
    np.testing.assert_array_equal(run.values("table", "gyro")[:, 0], record.data["rate"].to_numpy())
    np.testing.assert_allclose(run.values("table", "accel")[:, 0], record.data["acc"].to_numpy() * 9.80665, rtol=1e-15)
    assert run.sample_rate_hz == record.fs_hz and run.time_source == "LVM time column step"
    path, layout = _lvm(tmp_path, header_dx=0.0105)
    with pytest.warns(ImucharWarning, match=r"header Delta_X .* set \[layout\] sample_rate_hz in lvm.toml"):
        run = read_recording(path, layout)
    assert any("Delta_X" in w for w in run.warnings)


def test_lvm_channel_names_are_checked(tmp_path):
    path, _ = _lvm(tmp_path)
    layout = tmp_path / "bad.toml"
    layout.write_text('[layout]\nformat = "lvm"\n[devices.t.gyro]\ncolumns = ["rates"]\nunit = "deg/s"\n')
    with pytest.raises(ImucharError, match=r"channel 'rates' .* not in the file; did you mean 'rate'\?"):
        read_recording(path, load_layout(layout))


@pytest.mark.shared
def test_real_shaker_lvm_through_a_layout(shared_data, tmp_path):
    path = shared_data / "shaker_hrshm7" / "amp8_impact0.0_vibration0.5.lvm"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    layout = tmp_path / "shaker.toml"
    layout.write_text('[layout]\nformat = "lvm"\n[devices.base.accel]\ncolumns = ["accelerometer_base"]\nunit = "g"\n'
                      '[devices.board.accel]\ncolumns = ["accelerometer_board"]\nunit = "g"\n')
    with pytest.warns(ImucharWarning, match="header Delta_X"):
        record = read_lvm(path)
        run = read_recording(path, load_layout(layout))
    table = bias_std_table(run.channels)
    np.testing.assert_allclose(table.loc[("base", "accel", "x"), "std"],
                               record.data["accelerometer_base"].std() * 9.80665, rtol=1e-9)
    assert run.sample_rate_hz == pytest.approx(1652.89, rel=1e-4)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300))
def test_new_readers_raise_only_the_projects_error_on_random_bytes(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    for fmt, name, columns in (("rosbag", "run.bag", '["angular_velocity.x"]'), ("rosbag", "run.mcap",
                                                                                 '["angular_velocity.x"]'),
                               ("ulog", "run.ulg", '["gyro_rad[0]"]'), ("parquet", "run.parquet",
                                                                        '["gx"]'), ("lvm", "run.lvm", '["gx"]')):
        layout = folder / f"{fmt}.toml"
        time = '[time]\ncolumn = "t"\nunit = "s"\n' if fmt == "parquet" else ""
        layout.write_text(f'[layout]\nformat = "{fmt}"\n{time}[devices.d.gyro]\ncolumns = {columns}\nunit = "rad/s"\n')
        path = folder / name
        path.write_bytes(data)
        if name.endswith(".mcap"):
            (folder / "metadata.yaml").write_bytes(data[:50])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                read_recording(path, load_layout(layout))
        except ImucharError as exc:
            assert "\n" not in str(exc)


@pytest.mark.parametrize("name, fmt", [("ros_imu.toml", "rosbag"), ("px4_sensor_combined.toml", "ulog")])
def test_shipped_format_layouts_load(name, fmt):
    from conftest import ROOT

    layout = load_layout(ROOT / "data" / "layouts" / name)
    assert layout.format == fmt and all(len(spec.columns) == 3 for sensors in layout.devices.values()
                                        for spec in sensors.values())
