"""PX4 ULog through a layout: the real bench log against pyulog's own read, and tiny logs written here
(a minimal ULog writer: header, flag bits, formats, subscriptions, data) to pin multi-instance topics,
out-of-order timestamps and the errors.
"""

from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest

from imuchar_helpers.analysis.statistics import bias_std_table
from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.recording import read_recording
from imuchar_helpers.io.ulog import ulog_topics

from conftest import ULOG_COMBINED_LAYOUT

pytest.importorskip("pyulog")

ULOG_LAYOUT = ULOG_COMBINED_LAYOUT.replace("{device}", "px4")


def layout(tmp_path, extra=""):
    path = tmp_path / "ulog.toml"
    path.write_text(ULOG_LAYOUT.format(extra=extra))
    return load_layout(path)


#: The raw topics' format (PX4's sensor_gyro and sensor_accel: one instance per sensor, fields x, y, z).
RAW_TOPICS = ("sensor_gyro", "sensor_accel")


def write_ulog(path, topics):
    """A ULog file with ``topics = {(name, instance): (timestamp_us, gyro (n, 3), accel (n, 3))}`` (float32 fields);
    a raw topic (:data:`RAW_TOPICS`) takes ``(timestamp_us, xyz (n, 3))`` and has PX4's fields device_id, x, y, z.
    """
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))

    def message(kind, payload):
        out.extend(struct.pack("<HB", len(payload), ord(kind)) + payload)

    message("B", bytes(40))  # flag bits: no compatibility or incompatibility flags
    for name in sorted({name for name, _ in topics}):
        fields = ("uint32_t device_id;float x;float y;float z;" if name in RAW_TOPICS
                  else "float[3] gyro_rad;float[3] accelerometer_m_s2;")
        message("F", f"{name}:uint64_t timestamp;{fields}".encode())
    ids = {}
    for msg_id, (name, instance) in enumerate(topics):
        ids[(name, instance)] = msg_id
        message("A", struct.pack("<BH", instance, msg_id) + name.encode())
    for key, (stamps, *values) in topics.items():
        raw = key[0] in RAW_TOPICS
        for i in range(len(stamps)):
            body = (struct.pack("<QI3f", int(stamps[i]), 0x240000 + key[1], *values[0][i]) if raw
                    else struct.pack("<Q6f", int(stamps[i]), *values[0][i], *values[1][i]))
            message("D", struct.pack("<H", ids[key]) + body)
    path.write_bytes(bytes(out))
    return path


def samples(n, *, seed=0, step_us=4000):
    rng = np.random.default_rng(seed)
    stamps = 1_000_000 + step_us * np.arange(n)
    gyro = (np.array([0.001, -0.002, 0.003]) + 1e-3 * rng.standard_normal((n, 3))).astype(np.float32)
    accel = (np.array([0.0, 0.0, -9.81]) + 1e-2 * rng.standard_normal((n, 3))).astype(np.float32)
    return stamps, gyro, accel


def read(path, lay):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        run = read_recording(path, lay)
    return run, [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]


def test_tiny_log_values_and_microsecond_time(tmp_path):
    stamps, gyro, accel = samples(50)
    path = write_ulog(tmp_path / "log.ulg", {("sensor_combined", 0): (stamps, gyro, accel)})
    run, caught = read(path, layout(tmp_path))
    assert not caught and run.time_source == "sensor_combined timestamp"
    np.testing.assert_array_equal(run.time_s, stamps * 1e-6)
    np.testing.assert_allclose(run.values("px4", "gyro"), np.degrees(gyro.astype(float)), rtol=1e-15)
    np.testing.assert_array_equal(run.values("px4", "accel"), accel.astype(float))
    assert run.sample_rate_hz == pytest.approx(250.0)


def test_several_instances_need_instance(tmp_path):
    path = write_ulog(tmp_path / "log.ulg", {("sensor_combined", 0): samples(40), ("sensor_combined",
                                                                                   1): samples(20, seed=1,
                                                                                               step_us=8000)})
    with pytest.raises(ImucharError, match=r"2 instances of sensor_combined: sensor_combined instance 0 \(40 samples, "
                                           r"250 Hz\); sensor_combined instance 1 \(20 samples, 125 Hz\); set instance "
                                           r"= 0"):
        read(path, layout(tmp_path))
    run, _ = read(path, layout(tmp_path, "instance = 1"))
    assert len(run) == 20
    with pytest.raises(ImucharError, match=r"sensor_combined has no instance 3 .* fix instance in \[layout\]"):
        read(path, layout(tmp_path, "instance = 3"))
    assert {(t.name, t.instance, t.count) for t in ulog_topics(path)} == {("sensor_combined", 0, 40),
                                                                          ("sensor_combined", 1, 20)}


def test_out_of_order_timestamps_are_sorted_with_a_warning(tmp_path):
    stamps, gyro, accel = samples(30)
    stamps = stamps.copy()
    stamps[[12, 13]] = stamps[[13, 12]]
    path = write_ulog(tmp_path / "log.ulg", {("sensor_combined", 0): (stamps, gyro, accel)})
    run, caught = read(path, layout(tmp_path))
    assert any("1 sample(s) out of time order" in m for m in caught)
    assert np.all(np.diff(run.time_s) > 0)
    assert run.values("px4", "gyro")[12, 0] == pytest.approx(np.degrees(float(gyro[13, 0])), rel=1e-15)


@pytest.mark.parametrize("extra, replace, pattern", [
    ('topic = "sensor_combind"', None, r"no topic 'sensor_combind' .*did you mean 'sensor_combined'\?"),
    ("", ("gyro_rad[2]", "gyro_rad[3]"), r"column 'gyro_rad\[3\]' .* is not a field of sensor_combined; did you mean "
                                         r"'gyro_rad\[2\]'\?"),
    ('[time]\ncolumn = "timestamp_sample"', None, r"\[time\] column 'timestamp_sample' .* is not a field of "
                                                  r"sensor_combined"),
])
def test_errors_name_the_key_and_the_fix(tmp_path, extra, replace, pattern):
    path = write_ulog(tmp_path / "log.ulg", {("sensor_combined", 0): samples(10)})
    text = ULOG_LAYOUT.format(extra=extra) if "[time]" not in extra else ULOG_LAYOUT.format(extra="") + extra + "\n"
    if replace:
        text = text.replace(*replace)
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ImucharError, match=pattern):
        read(path, load_layout(tmp_path / "bad.toml"))


def test_not_a_ulog(tmp_path):
    junk = tmp_path / "junk.ulg"
    junk.write_bytes(b"ULog but not really")
    with pytest.raises(ImucharError, match=r"junk.ulg: cannot be read as a PX4 ULog"):
        read(junk, layout(tmp_path))


@pytest.mark.shared
def test_real_px4_log_bias_and_std_match_pyulogs_own_read(shared_data, tmp_path):
    from pyulog import ULog

    path = shared_data / "logformats" / "pyulog_sample.ulg"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    run, caught = read(path, layout(tmp_path, 'topic = "sensor_combined"'))
    data = ULog(str(path)).get_dataset("sensor_combined").data
    gyro = np.column_stack([data[f"gyro_rad[{i}]"] for i in range(3)]).astype(np.float64)
    accel = np.column_stack([data[f"accelerometer_m_s2[{i}]"] for i in range(3)]).astype(np.float64)
    table = bias_std_table(run.channels)
    np.testing.assert_allclose(table["bias"].to_numpy(), np.concatenate([np.degrees(gyro.mean(axis=0)),
                                                                         accel.mean(axis=0)]), rtol=1e-9)
    np.testing.assert_allclose(table["std"].to_numpy(),
                               np.concatenate([np.degrees(gyro.std(axis=0, ddof=1)),
                                               accel.std(axis=0, ddof=1)]), rtol=1e-9)
    # README: 250 Hz over 68.9 s with logger dropouts of 31 and 62 ms inside the topic's span.
    assert len(run) == 17_070
    assert run.time_s[-1] - run.time_s[0] == pytest.approx(68.88, abs=0.01)
    assert any("2 dropout(s)" in m and "largest 62 ms" in m for m in caught)


# --------------------------------------------------------------------------- several IMUs in one log


def raw(n, *, fs, noise, seed, offset=(0.01, -0.02, 0.03), t0_us=1_000_000):
    """``n`` samples of a raw topic at ``fs`` Hz: ``offset`` plus white noise of std ``noise`` (float32)."""
    rng = np.random.default_rng(seed)
    stamps = t0_us + np.round(np.arange(n) * 1e6 / fs).astype(np.int64)
    return stamps, (np.array(offset) + noise * rng.standard_normal((n, 3))).astype(np.float32)


TWO_GYROS = """[layout]
format = "ulog"
topic = "sensor_gyro"

[devices.g0]
instance = 0
[devices.g0.gyro]
columns = ["x", "y", "z"]
unit = "rad/s"

[devices.g1]
{g1}
[devices.g1.gyro]
columns = ["x", "y", "z"]
unit = "rad/s"
"""


def two_gyro_log(tmp_path):
    """sensor_gyro instance 0 at 200 Hz (noise 1e-3 rad/s) and instance 1 at 100 Hz (3e-3 rad/s, 3 ms later)."""
    return write_ulog(tmp_path / "two.ulg", {("sensor_gyro", 0): raw(2000, fs=200.0, noise=1e-3, seed=1),
                                             ("sensor_gyro", 1): raw(1000, fs=100.0, noise=3e-3, seed=2,
                                                                     offset=(-0.05, 0.0, 0.02), t0_us=1_003_000)})


def gyro_layout(tmp_path, g1="instance = 1", name="two.toml"):
    path = tmp_path / name
    path.write_text(TWO_GYROS.format(g1=g1))
    return load_layout(path)


def test_devices_on_two_sensor_gyro_instances_are_read_each_on_its_own_clock(tmp_path):
    from imuchar_helpers.io.recording import read_parts
    from imuchar_helpers.io.records import RunParts

    path = two_gyro_log(tmp_path)
    lay = gyro_layout(tmp_path)
    assert lay.device_instances == {"g0": 0, "g1": 1} and lay.device_topics == {} and lay.instance is None
    assert lay.clock_groups() == (("g0",), ("g1",)) and lay.clock_name("g1") == "sensor_gyro instance 1"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        data = read_parts(path, lay)
    assert not [w for w in caught if issubclass(w.category, ImucharWarning)]
    assert isinstance(data, RunParts) and data.devices == ("g0", "g1")
    g0, g1 = data.data_for("g0"), data.data_for("g1")
    assert (len(g0), len(g1)) == (2000, 1000)
    assert g0.sample_rate_hz == pytest.approx(200.0, rel=1e-6) and g1.sample_rate_hz == pytest.approx(100.0, rel=1e-6)
    stamps0, values0 = raw(2000, fs=200.0, noise=1e-3, seed=1)
    stamps1, values1 = raw(1000, fs=100.0, noise=3e-3, seed=2, offset=(-0.05, 0.0, 0.02), t0_us=1_003_000)
    np.testing.assert_array_equal(g0.time_s, stamps0 * 1e-6)  # each its own stamps, never resampled
    np.testing.assert_array_equal(g1.time_s, stamps1 * 1e-6)
    np.testing.assert_allclose(g0.values("g0", "gyro"), np.degrees(values0.astype(float)), rtol=1e-15)
    np.testing.assert_allclose(g1.values("g1", "gyro"), np.degrees(values1.astype(float)), rtol=1e-15)
    assert g1.time_source == "sensor_gyro instance 1 timestamp" and list(g1.channels.columns.get_level_values(0)) == [
        "g1"] * 3
    std0, std1 = (d.values(n, "gyro").std(axis=0, ddof=1) for d, n in ((g0, "g0"), (g1, "g1")))
    np.testing.assert_allclose(std0, np.degrees(1e-3), rtol=0.1)  # deg/s
    np.testing.assert_allclose(std1, np.degrees(3e-3), rtol=0.1)
    with pytest.raises(ImucharError, match=r"different topic instances \(g0 on sensor_gyro instance 0, g1 on "
                                           r"sensor_gyro instance 1\).*read_parts"):
        read_recording(path, lay)
    only = read_parts(path, lay, devices=["g1"])
    assert not isinstance(only, RunParts) and len(only) == 1000
    # a device's own topic, with the layout's instance: the same clock as a device of that topic instance
    (tmp_path / "same.toml").write_text(
        '[layout]\nformat = "ulog"\ninstance = 1\n\n[devices.g0]\ntopic = "sensor_gyro"\ninstance = 1\n'
        '[devices.g0.gyro]\ncolumns = ["x"]\nunit = "rad/s"\n\n[devices.g1]\ntopic = "sensor_gyro"\n'
        '[devices.g1.gyro]\ncolumns = ["y", "z"]\naxes = ["y", "z"]\nunit = "rad/s"\n')
    both = load_layout(tmp_path / "same.toml")
    assert both.clock_groups() == (("g0", "g1"),) and both.clock_name("g0") == "sensor_gyro instance 1"
    np.testing.assert_array_equal(read_parts(path, both).time_s, stamps1 * 1e-6)


def test_one_field_on_two_instances_is_two_quantities_on_one_it_is_mapped_twice(tmp_path):
    assert gyro_layout(tmp_path).devices["g1"]["gyro"].columns == ("x", "y", "z")
    with pytest.raises(ImucharError, match=r"column 'x' of sensor_gyro instance 0 is mapped twice, as g0 gyro x and "
                                           r"as g1 gyro x"):
        gyro_layout(tmp_path, "instance = 0")


@pytest.mark.parametrize("g1, fmt, pattern", [
    ("instance = true", "ulog", r"two.toml: instance in \[devices.g1\] must be a topic instance number "
                                r"\(0, 1, \.\.\.\) without quotes, not True; fix it or remove it"),
    ("instance = -1", "ulog", r"instance in \[devices.g1\] must be a topic instance number .* not -1"),
    ('instance = "1"', "ulog", r"instance in \[devices.g1\] must be a topic instance number .* not '1'"),
    ("instance = 1.0", "ulog", r"instance in \[devices.g1\] must be a topic instance number .* not 1.0"),
    ("instance = 1", "rosbag", r"two.toml: instance in \[devices.g1\] is for ulog layouts .*not format = \"rosbag\"; "
                               r"remove it"),
    ("instance = 1", "csv", r"instance in \[devices.g1\] is for ulog layouts .*not format = \"csv\"; remove it"),
    ("topic = 3", "ulog", r"topic in \[devices.g1\] must be a topic name such as \"sensor_gyro\", not 3"),
    ("instanc = 1", "ulog", r"unknown key 'instanc' in \[devices.g1\]; did you mean 'instance'\?"),
])
def test_a_bad_device_instance_is_one_line_naming_the_key_and_the_fix(tmp_path, g1, fmt, pattern):
    text = TWO_GYROS.format(g1=g1).replace('format = "ulog"', f'format = "{fmt}"')
    if fmt != "ulog":
        text = text.replace('topic = "sensor_gyro"\n', "").replace("[devices.g0]\ninstance = 0\n", "")
        text = text.replace('["x", "y", "z"]', '["angular_velocity.x"]' if fmt == "rosbag" else '["gx"]')
        text += 'sample_rate_hz = 1\n' if fmt == "csv" else ""
        text = text.replace("[layout]\n", "[layout]\nsample_rate_hz = 1\n") if fmt == "csv" else text
    (tmp_path / "two.toml").write_text(text)
    with pytest.raises(ImucharError, match=pattern) as error:
        load_layout(tmp_path / "two.toml")
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("g1, pattern", [
    ("instance = 4", r"two.ulg: sensor_gyro has no instance 4 \(layout two.toml\); it has sensor_gyro instance 0 "
                     r"\(2000 samples, 200 Hz\); sensor_gyro instance 1 \(1000 samples, 100 Hz\); fix instance in "
                     r"\[devices.g1\]"),
    ('topic = "sensor_gyr"\ninstance = 1', r"two.ulg: the log has no topic 'sensor_gyr' \(layout two.toml\); did you "
                                           r"mean 'sensor_gyro'\?; its IMU topics are sensor_gyro instance 0 .*; set "
                                           r"topic = \"...\" in \[devices.g1\]"),
    ('topic = "sensor_gyro"', r"two.ulg: the log has 2 instances of sensor_gyro: sensor_gyro instance 0 \(2000 "
                              r"samples, 200 Hz\); sensor_gyro instance 1 \(1000 samples, 100 Hz\); set instance = 0 "
                              r"\(or another of them\) in \[devices.g1\]"),
])
def test_a_missing_topic_or_instance_names_the_device_those_present_and_the_fix(tmp_path, g1, pattern):
    from imuchar_helpers.io.recording import read_parts

    path = two_gyro_log(tmp_path)
    with pytest.raises(ImucharError, match=pattern) as error:
        read_parts(path, gyro_layout(tmp_path, g1))
    assert "\n" not in str(error.value)


def four_sensor_log(tmp_path, seconds=10.0, name="px4.ulg", *, rates_hz=(200.0, 100.0)):
    """A log as PX4 writes it with raw sensors: sensor_combined (the first IMU, at 1.25 times its rate) and two IMUs'
    sensor_gyro and sensor_accel (IMU 0 at ``rates_hz[0]``, 200 Hz by default; IMU 1 at ``rates_hz[1]``, 100 Hz, with
    three times the noise).
    """
    fs0, fs1 = rates_hz
    n0, n1 = int(fs0 * seconds), int(fs1 * seconds)
    return write_ulog(tmp_path / name, {
        ("sensor_combined", 0): samples(int(1.25 * fs0 * seconds), step_us=round(1e6 / (1.25 * fs0))),
        ("sensor_gyro", 0): raw(n0, fs=fs0, noise=1e-3, seed=1),
        ("sensor_gyro", 1): raw(n1, fs=fs1, noise=3e-3, seed=2, t0_us=1_002_000),
        ("sensor_accel", 0): raw(n0, fs=fs0, noise=1e-2, seed=3, offset=(0.0, 0.0, -9.81), t0_us=1_001_000),
        ("sensor_accel", 1): raw(n1, fs=fs1, noise=3e-2, seed=4, offset=(0.0, 0.0, -9.81), t0_us=1_004_000),
    })


def test_the_guess_of_a_log_with_two_imus_is_one_device_per_raw_topic_instance_and_reads_back(tmp_path):
    from imuchar_helpers.io.layout_guess import guess
    from imuchar_helpers.io.recording import read_parts
    from imuchar_helpers.io.records import RunParts

    path = four_sensor_log(tmp_path)
    result = guess(path)
    assert result.device_topics == (("gyro0", "sensor_gyro instance 0"), ("gyro1", "sensor_gyro instance 1"),
                                    ("accel0", "sensor_accel instance 0"), ("accel1", "sensor_accel instance 1"))
    assert any("2 instance(s) of sensor_gyro, 2 instance(s) of sensor_accel, one per IMU: one device per topic "
               "instance, each on its own clock; sensor_combined left out" in note for note in result.notes)
    assert "gyro1: x, y, z of sensor_gyro instance 1 (1000 samples, 100 Hz), in rad/s" in "\n".join(result.notes)
    assert "#   sensor_gyro instance 1 (1000 samples, 100 Hz)" in result.toml
    (tmp_path / "guess.toml").write_text(result.toml)
    lay = load_layout(tmp_path / "guess.toml")
    assert lay.topic is None and lay.device_instances == {"gyro0": 0, "gyro1": 1, "accel0": 0, "accel1": 1}
    assert lay.devices["accel1"]["accel"].unit == "m/s^2" and set(lay.devices["gyro0"]) == {"gyro"}
    data = read_parts(path, lay)
    assert isinstance(data, RunParts) and data.devices == ("gyro0", "gyro1", "accel0", "accel1")
    assert [len(part) for part in data.parts] == [2000, 1000, 2000, 1000]
    np.testing.assert_allclose(data.values("accel1", "accel").mean(axis=0), [0.0, 0.0, -9.81], atol=0.01)
    assert data.data_for("accel0").time_s[0] == pytest.approx(1.001)


def test_the_guess_of_a_combined_log_is_unchanged_by_one_raw_instance(tmp_path):
    from imuchar_helpers.io.layout_guess import guess

    alone = write_ulog(tmp_path / "alone.ulg", {("sensor_combined", 0): samples(100)})
    with_raw = write_ulog(tmp_path / "alone2.ulg", {("sensor_combined", 0): samples(100),
                                                    ("sensor_gyro", 0): raw(80, fs=200.0, noise=1e-3, seed=1)})
    first, second = guess(alone), guess(with_raw)
    assert 'topic = "sensor_combined"  # the gyro and accelerometer on one clock' in first.toml
    assert "[devices.px4.gyro]" in first.toml and "instance =" not in first.toml and first.device_topics == ()
    body = first.toml.split("[layout]")[1].replace('"alone"', '"alone2"')
    assert second.toml.split("[layout]")[1] == body  # one IMU: sensor_combined as before


def test_the_guess_of_a_log_with_raw_topics_only_takes_both_sensors(tmp_path):
    from imuchar_helpers.io.layout_guess import guess

    path = write_ulog(tmp_path / "raw.ulg", {("sensor_gyro", 0): raw(400, fs=200.0, noise=1e-3, seed=1),
                                             ("sensor_accel", 0): raw(400, fs=200.0, noise=1e-2, seed=2)})
    result = guess(path)
    assert [d for d, _ in result.device_topics] == ["gyro0", "accel0"]
    assert "sensor_combined" not in result.notes[1]
    (tmp_path / "raw.toml").write_text(result.toml)
    assert load_layout(tmp_path / "raw.toml").clock_groups() == (("gyro0",), ("accel0",))
