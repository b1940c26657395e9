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


def write_ulog(path, topics):
    """A ULog file with ``topics = {(name, instance): (timestamp_us, gyro (n, 3), accel (n, 3))}`` (float32 fields)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))

    def message(kind, payload):
        out.extend(struct.pack("<HB", len(payload), ord(kind)) + payload)

    message("B", bytes(40))  # flag bits: no compatibility or incompatibility flags
    for name in sorted({name for name, _ in topics}):
        message("F", f"{name}:uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2;".encode())
    ids = {}
    for msg_id, (name, instance) in enumerate(topics):
        ids[(name, instance)] = msg_id
        message("A", struct.pack("<BH", instance, msg_id) + name.encode())
    for key, (stamps, gyro, accel) in topics.items():
        for i in range(len(stamps)):
            message("D", struct.pack("<H", ids[key]) + struct.pack("<Q6f", int(stamps[i]), *gyro[i], *accel[i]))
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
