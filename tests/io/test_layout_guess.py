"""`make new-layout`: the guessed layout loads, maps the columns a person would, labels every guess with its
evidence, and never assumes a rate.
"""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.layout_guess import guess, guess_layout
from imuchar_helpers.io.layout_guess.names import parse_name
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.io.recording import read_recording

from conftest import ROOT, write_simple_csv


def _load(tmp_path, text, name="guess.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_layout(path)


def test_samsung_recording_guess_matches_the_shipped_layout(tmp_path):
    csv = ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz"
    result = guess(csv)
    guessed, shipped = _load(tmp_path, result.toml), load_layout(ROOT / "data/layouts/samsung_s5.toml")
    assert guessed.time_column == "t_s" and guessed.time_unit == "s"
    (device,) = guessed.devices
    assert guessed.devices[device]["gyro"].columns == shipped.devices["phone"]["gyro"].columns
    assert guessed.devices[device]["gyro"].unit == "rad/s"
    assert guessed.devices[device]["accel"].unit == "m/s^2"
    assert any("gyro_out_x_rads" in note and "not used" in note for note in result.notes)


@pytest.mark.parametrize("name, sensor, axis, unit", [
    ("gx", "gyro", "x", None), ("gyro_x", "gyro", "x", None), ("wx", "gyro", "x", None),
    ("angular_velocity_x", "gyro", "x", None), ("omega_x", "gyro", "x", None), ("ax", "accel", "x", None),
    ("acc_x", "accel", "x", None), ("accel_x", "accel", "x", None), ("linear_acceleration_x", "accel", "x", None),
    ("gyro_y_dps", "gyro", "y", "deg/s"), ("gz_rads", "gyro", "z", "rad/s"), ("omega_z_rad_s", "gyro", "z", "rad/s"),
    ("acc_z_g", "accel", "z", "g"), ("ay_mps2", "accel", "y", "m/s^2"), ("accel_x_mg", "accel", "x", "mg"),
    ("GyroX", "gyro", "x", None), ("AccY [m/s^2]", "accel", "y", "m/s^2"), ("gyro_rad[2]", "gyro", "z", "rad/s"),
    ("accelerometer_m_s2[0]", "accel", "x", "m/s^2"), ("field.angular_velocity.y", "gyro", "y", None),
    ("rate_dps", "gyro", None, "deg/s"), ("wz_dph", "gyro", "z", "deg/h"),
])
def test_common_names_and_unit_suffixes(name, sensor, axis, unit):
    parsed = parse_name(name)
    assert parsed is not None, name
    assert (parsed.sensor, parsed.axis, parsed.unit) == (sensor, axis, unit)


@pytest.mark.parametrize("name", ["temperature", "mag_x", "sample_rate", "counter", "status"])
def test_other_names_are_not_sensors(name):
    assert parse_name(name) is None


def test_short_names_and_units_from_values(tmp_path):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=200)  # columns t_ms, gx.., ax..; gyro in rad/s and accel in g, neither named
    result = guess(csv)
    layout = _load(tmp_path, result.toml)
    assert layout.time_unit == "ms"
    assert layout.devices["imu"]["accel"].unit == "g"  # |mean| ≈ 1 at rest
    assert layout.devices["imu"]["gyro"].columns == ("gx", "gy", "gz")
    assert layout.devices["imu"]["gyro"].unit == "rad/s"  # noise about 1e-4 rad/s: implausibly quiet in deg/s
    assert "# GUESS: from noise" in result.toml and "the only plausible unit" in result.toml
    run = read_run(csv, layout)
    assert np.isfinite(run.values("imu", "gyro")).all()


def test_small_rad_s_values_are_not_taken_for_deg_s(tmp_path):
    rng = np.random.default_rng(2)
    csv = tmp_path / "g.csv"
    n = 3000
    values = np.radians(0.1) + np.radians(0.05) * rng.standard_normal((n, 3))  # about 1e-3 rad/s, a MEMS at 100 Hz
    csv.write_text("t,gyro_x,gyro_y,gyro_z\n" + "".join(f"{i / 100:.2f},{a:.6g},{b:.6g},{c:.6g}\n" for i,
                                                        (a, b, c) in enumerate(values)))
    layout = _load(tmp_path, guess_layout(csv))
    assert layout.devices["imu"]["gyro"].unit == "rad/s"
    degrees = tmp_path / "d.csv"
    degrees.write_text("t,gyro_x,gyro_y,gyro_z\n" + "".join(f"{i / 100:.2f},{a:.6g},{b:.6g},{c:.6g}\n"
                                                          for i, (a, b, c) in enumerate(np.degrees(values))))
    assert _load(tmp_path, guess_layout(degrees), "d.toml").devices["imu"]["gyro"].unit == "deg/s"


def test_six_channels_without_header_or_time_ask_for_the_rate(tmp_path):
    rng = np.random.default_rng(4)
    n = 2000
    gyro = np.radians([0.2, -0.1, 0.3]) + np.radians(0.05) * rng.standard_normal((n, 3))
    accel = np.array([0.02, -0.03, 1.0]) + 0.002 * rng.standard_normal((n, 3))
    csv = tmp_path / "six.csv"
    np.savetxt(csv, np.column_stack([accel, gyro]), delimiter=",", fmt="%.7g")  # accelerometer first
    result = guess(csv)
    assert result.needs_rate and "# sample_rate_hz = <rate in Hz>" in result.toml
    assert "100" not in result.toml.split("[devices")[0], "no rate is assumed"
    with pytest.raises(ImucharError, match="neither a \\[time\\] column nor \\[layout\\] sample_rate_hz"):
        _load(tmp_path, result.toml)
    confirmed = result.toml.replace("# sample_rate_hz = <rate in Hz>", "sample_rate_hz = 100")
    layout = _load(tmp_path, confirmed, "confirmed.toml")
    assert layout.devices["imu"]["accel"].columns == (1, 2, 3) and layout.devices["imu"]["accel"].unit == "g"
    assert layout.devices["imu"]["gyro"].columns == (4, 5, 6) and layout.devices["imu"]["gyro"].unit == "rad/s"
    assert "GUESS: columns 1, 2, 3 are an accelerometer" in result.toml
    with_rate = guess(csv, rate_hz=100.0)
    assert not with_rate.needs_rate and "sample_rate_hz = 100  # given on the command line" in with_rate.toml
    run = read_recording(csv, _load(tmp_path, with_rate.toml, "r.toml"))
    assert run.sample_rate_hz == 100.0 and len(run) == n


def test_one_column_file_is_a_single_axis_gyro(tmp_path):
    rng = np.random.default_rng(5)
    csv = tmp_path / "fog.csv"
    rate = 0.5 + 0.02 * rng.standard_normal(4000)
    rate[[100, 900, 2500]] += 5.0  # outliers
    np.savetxt(csv, rate, fmt="%.6f")
    result = guess(csv, rate_hz=200.0)
    layout = _load(tmp_path, result.toml)
    gyro = layout.devices["imu"]["gyro"]
    assert gyro.columns == (1,) and gyro.axes == ("x",) and gyro.unit == "deg/s"
    assert "a single-axis sensor" in result.toml
    assert "[2, 3, 4]" not in result.toml
    run = read_recording(csv, layout)
    assert run.channels.shape == (4000, 1)


def test_named_single_axis_gyro(tmp_path):
    csv = tmp_path / "rate.csv"
    csv.write_text("time_s,gyro_z_dps\n" + "".join(f"{i * 0.01:.2f},{0.1 + 0.01 * ((i * 7919) % 13 - 6):.4f}\n"
                                                    for i in range(500)))
    layout = _load(tmp_path, guess_layout(csv))
    assert layout.devices["imu"]["gyro"].columns == ("gyro_z_dps",) and layout.devices["imu"]["gyro"].axes == ("z",)
    assert layout.devices["imu"]["gyro"].unit == "deg/s" and layout.time_unit == "s"


def test_epoch_times_and_headerless_time(tmp_path):
    csv = tmp_path / "raw.csv"
    csv.write_text("\n".join(f"{1_700_000_000_000 + 20 * i},{0.01 * np.sin(i)},{0.2},{0.3 + 0.001 * (i % 3)}"
                             for i in range(50)))
    result = guess(csv)
    assert "header = false" in result.toml and 'unit = "ms"' in result.toml and "Unix epoch ms" in result.toml
    layout = _load(tmp_path, result.toml)
    assert layout.time_column == 1 and layout.devices["imu"]["gyro"].columns == (2, 3, 4)


def test_every_guess_is_labelled(tmp_path):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=200)
    result = guess(csv)
    for line in result.toml.splitlines():
        if line.startswith(("unit =", "column =")):
            assert "# GUESS:" in line, line
    assert result.notes and all("GUESS" in note or note.startswith("time:") for note in result.notes)


@pytest.mark.shared
@pytest.mark.slow
def test_bags_and_px4_logs_are_guessed(shared_data, tmp_path):
    folder = shared_data / "logformats"
    if not folder.is_dir():
        pytest.skip("logformats not found")
    bag = guess(folder / "phidgets_imu_upside_down.bag")
    assert "#   /imu/data_raw (sensor_msgs/msg/Imu, 13964 messages, 248.3 Hz)" in bag.toml
    assert "#   /imu/mag (sensor_msgs/msg/MagneticField, 13964 messages" in bag.toml
    layout = _load(tmp_path, bag.toml, "bag.toml")
    assert layout.format == "rosbag" and layout.topic == "/imu/data_raw"
    assert len(read_recording(folder / "phidgets_imu_upside_down.bag", layout)) == 13_964
    ros2 = _load(tmp_path, guess(folder / "ros2_mcap_phidgets_upside_down").toml, "ros2.toml")
    assert ros2.topic == "/imu/data_raw"
    ulog = guess(folder / "pyulog_sample.ulg")
    assert "sensor_combined instance 0 (17070 samples" in ulog.toml
    layout = _load(tmp_path, ulog.toml, "ulog.toml")
    assert layout.devices["px4"]["gyro"].columns == ("gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]")


def test_missing_file():
    with pytest.raises(ImucharError, match="file not found"):
        guess_layout("/nonexistent.csv")


def test_parquet_and_lvm_tables_are_guessed(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(7)
    n = 3000
    table = {"timestamp_us": (np.arange(n) * 5000).astype(np.int64),
             **{f"gyro_{a}_dps": 0.2 + 0.05 * rng.standard_normal(n) for a in "xyz"},
             **{f"acc_{a}": v + 0.01 * rng.standard_normal(n) for a, v in zip("xyz", (0.0, 0.0, -9.81))}}
    path = tmp_path / "log.parquet"
    pq.write_table(pa.table(table), path)
    result = guess(path)
    layout = _load(tmp_path, result.toml, "pq.toml")
    assert layout.format == "parquet" and layout.time_column == "timestamp_us" and layout.time_unit == "us"
    assert layout.devices["imu"]["gyro"].unit == "deg/s" and layout.devices["imu"]["accel"].unit == "m/s^2"
    run = read_recording(path, layout)
    assert run.sample_rate_hz == pytest.approx(200.0)

    lvm = tmp_path / "rig.lvm"
    header = ("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tNo\n"
              "***End_of_Header***\t\n\n"
              "Channels\t2\nSamples\t500\t500\nX0\t0\t0\nDelta_X\t1\t0.01\n***End_of_Header***\t\n"
              "X_Value\ttime\tgyro_z_dps\tComment\n")
    lvm.write_text(header + "".join(f"\t{k * 0.01:.6f}\t{0.1 + 0.01 * rng.standard_normal():.6f}\n"
                                    for k in range(500)))
    result = guess(lvm)
    layout = _load(tmp_path, result.toml, "lvm.toml")
    assert layout.format == "lvm" and layout.devices["imu"]["gyro"].columns == ("gyro_z_dps",)
    assert layout.devices["imu"]["gyro"].axes == ("z",)
    assert read_recording(lvm, layout).sample_rate_hz == pytest.approx(100.0)


def test_gyro_unit_from_values_is_right_across_realistic_gyros():
    """Monte Carlo over MEMS-to-tactical noise (0.02–3 deg/√h), 10 Hz to 1 kHz, biases within ±2 deg/s: the
    unit guessed from the values is right every time, for rad/s and deg/s files alike.

    (Outside that range the two readings can both be plausible: a 10 deg/√h part in rad/s reads as a 0.17 deg/√h
    part in deg/s, which is why the guess is labelled and the chapter warns.)
    """
    from imuchar_helpers.io.layout_guess.evidence import gyro_unit
    from imuchar_helpers.units import GYRO_UNITS_TO_DEG_S

    rng = np.random.default_rng(11)
    wrong = []
    for arw in (0.02, 0.1, 0.3, 1.0, 3.0):
        for fs in (10.0, 100.0, 1000.0):
            for unit in ("deg/s", "rad/s"):
                for _ in range(5):
                    deg_s = rng.uniform(-2, 2, 3) + arw / 60 * np.sqrt(fs) * rng.standard_normal((3000, 3))
                    guessed, _ = gyro_unit(deg_s / GYRO_UNITS_TO_DEG_S[unit], fs)
                    if guessed != unit:
                        wrong.append((arw, fs, unit, guessed))
    assert not wrong, wrong
