"""The still detector: known still and moving spans from gyro and accelerometer, and the real logs."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis.stillness import StillThresholds, detect_stillness, motion_message
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2 as G

FS = 200.0


def _still_record(seconds: float, *, fs: float = FS, gyro_noise: float = 0.1, accel_noise: float = 0.01, seed: int = 0):
    """A still IMU, z up: gyro bias (0.3, -0.2, 0.5) deg/s, accelerometer reading +g on z."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    gyro = [b + gyro_noise * rng.standard_normal(n) for b in (0.3, -0.2, 0.5)]
    accel = [0.05 + accel_noise * rng.standard_normal(n), -0.03 + accel_noise * rng.standard_normal(n),
             G + accel_noise * rng.standard_normal(n)]
    return t, gyro, accel


def _spans_near(found, truth, tol=1.0):
    return len(found) == len(truth) and all(abs(a - c) <= tol and abs(b - d) <= tol for (a, b),
                                            (c, d) in zip(found, truth))


def test_a_rotation_is_found_with_its_spans_within_one_second():
    t, gyro, accel = _still_record(120.0)
    turning = (t >= 40.0) & (t < 55.0)
    gyro[2] = gyro[2] + 25.0 * np.sin(np.pi * (t - 40.0) / 15.0) * turning  # a hand turn about z, up to 25 deg/s
    still = detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, FS)
    assert _spans_near(still.spans_s, [(0.0, 40.0), (55.0, 120.0)])
    assert still.moves and 12.0 <= still.moving_s <= 16.0
    assert 24.0 < still.largest_rate_deg_s < 26.0
    message = motion_message(still, source="f.csv")
    assert message.startswith("f.csv: the record moves in ") and "largest rate 2" in message and "40.0 s" in message


def test_a_translation_with_vibration_is_found_from_the_accelerometer_alone():
    t, gyro, accel = _still_record(120.0)
    push = (t >= 30.0) & (t < 45.0)
    accel[0] = accel[0] + push * (1.0 * np.sin(2 * np.pi * (t - 30.0) / 15.0) + 2.0 * np.sin(2 * np.pi * 23.0 * t))
    still = detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, FS)
    assert _spans_near(still.spans_s, [(0.0, 30.0), (45.0, 120.0)])
    assert set(still.reasons) <= {"accel spread", "accel vibration", "gravity"} and still.reasons
    assert still.largest_rate_deg_s < 0.1
    # the gyro alone sees nothing: the accelerometer is what finds it
    assert not detect_stillness(t, {"imu": {"gyro": gyro}}, FS).moves


def test_a_part_with_one_or_two_accelerometer_axes_is_judged_without_gravity():
    """With fewer than three accelerometer axes there is no |f| to compare with g; the other tests still run."""
    t, gyro, accel = _still_record(120.0)
    push = (t >= 30.0) & (t < 45.0)
    for axes in (accel[:1], accel[:2]):
        moved = [axes[0] + push * 2.0 * np.sin(2 * np.pi * 23.0 * t)] + list(axes[1:])
        still = detect_stillness(t, {"imu": {"gyro": gyro, "accel": moved}}, FS)
        assert _spans_near(still.spans_s, [(0.0, 30.0), (45.0, 120.0)])
        assert "gravity" not in still.reasons and still.reasons and still.largest_accel_deviation_m_s2 == 0.0
        assert not detect_stillness(t, {"imu": {"gyro": gyro, "accel": list(axes)}}, FS).moves


def test_a_record_that_moves_throughout_has_no_still_span_and_warns():
    t, gyro, accel = _still_record(90.0, seed=2)
    gyro[2] = gyro[2] + 10.0 * np.sin(2 * np.pi * 0.4 * t)  # swinging all the time
    accel[1] = accel[1] + 0.5 * np.sin(2 * np.pi * 0.4 * t)
    still = detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, FS)
    assert still.spans_s == () and still.moves and still.moving_s > 85.0
    # the thresholds are absolute: a record is not judged against its own spread
    assert "still spans: none" in motion_message(still, source="f.csv")


def test_a_noisy_part_at_a_high_rate_a_drift_and_a_spike_are_not_motion():
    from imuchar_helpers.analysis.noise import random_walk_noise

    rng = np.random.default_rng(4)
    # a noisy MEMS part at 1 kHz
    t, gyro, accel = _still_record(600.0, fs=1000.0, gyro_noise=1.5, accel_noise=0.3, seed=4)
    gyro = [g + random_walk_noise(t.size, 1000.0, 0.3 / 60, rng=rng) for g in gyro]  # bias walk of tenths of deg/s
    gyro[2][12_345] += 5000.0  # one spike: one window at most
    still = detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, 1000.0)
    assert not still.moves
    assert still.longest_span_s[1] - still.longest_span_s[0] > 500.0


def test_thresholds_are_physical_and_overridable():
    t, gyro, accel = _still_record(60.0)
    gyro[0] = gyro[0] + 0.8 * ((t > 20) & (t < 30))  # a slow 0.8 deg/s turn: under the default 1 deg/s
    assert not detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, FS).moves
    tight = StillThresholds.from_overrides({"gyro_rate_deg_s": 0.5})
    assert detect_stillness(t, {"imu": {"gyro": gyro, "accel": accel}}, FS, thresholds=tight).moves
    # free fall or a vehicle accelerating: |f| far from local gravity; the local value is a threshold too
    accel_g = [a.copy() for a in accel]
    accel_g[2] = accel_g[2] * 0 + 9.0
    assert detect_stillness(t, {"imu": {"accel": accel_g}}, FS).moves
    local = StillThresholds.from_overrides({}, {"gravity_m_s2": 9.0})
    assert not detect_stillness(t, {"imu": {"accel": accel_g}}, FS, thresholds=local).moves


def test_the_real_phone_record_is_still(samsung_gyro_rad_s):
    gyro = list(np.degrees(samsung_gyro_rad_s).T)
    t = np.arange(gyro[0].size) / 10.0
    still = detect_stillness(t, {"phone": {"gyro": gyro}}, 10.0)
    assert not still.moves and still.moving.size > 10_000 and not still.moving.any()


def _log(shared_data, name):
    import tempfile
    import warnings
    from pathlib import Path

    from imuchar_helpers.chapters.quick import recording_path
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.layout_guess import guess
    from imuchar_helpers.io.recording import read_recording

    path = shared_data / "logformats" / name
    if not path.exists():
        pytest.skip(f"{path} not found")
    layout = Path(tempfile.mkdtemp()) / "layout.toml"
    layout.write_text(guess(path).toml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = read_recording(recording_path(path), load_layout(layout))
    devices = {d: {s: [data.channels[d][s][a].to_numpy() for a in data.axes(d, s)] for s in data.sensors(d)}
               for d in data.devices}
    return detect_stillness(data.time_s, devices, data.sample_rate_hz)


@pytest.mark.shared
def test_the_real_px4_bench_log_is_still_from_seven_seconds(shared_data):
    still = _log(shared_data, "pyulog_sample.ulg")
    assert still.moves
    start, end = still.longest_span_s
    assert abs(start - 7.0) <= 1.0 and end > 68.0  # static from about 7 s to the end (its README)


@pytest.mark.shared
@pytest.mark.parametrize("name", ["phidgets_imu_upside_down.bag", "ros2_mcap_phidgets_upside_down"])
@pytest.mark.slow
def test_the_real_hand_turned_bag_moves_nearly_throughout(shared_data, name):
    still = _log(shared_data, name)
    assert still.moves and still.moving_s > 0.9 * still.duration_s
    assert still.largest_rate_deg_s > 25.0
    assert all(b - a < 2.0 for a, b in still.spans_s)  # at rest only briefly, at the ends
