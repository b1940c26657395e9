"""Gyro unit sanity: a gyro declared deg/s whose noise and bias are those of rad/s (or the reverse) is warned about
with its evidence, as accelerometers are; a moving start does not make a right unit look wrong.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.quality import unit_warnings
from imuchar_helpers.errors import ImucharWarning
from imuchar_helpers.units import GYRO_UNITS_TO_DEG_S, gyro_unit_evidence, white_noise_std


def _gyro(values_deg_s: np.ndarray) -> pd.DataFrame:
    frame = pd.DataFrame(values_deg_s, columns=pd.MultiIndex.from_tuples(
        [("d", "gyro", a) for a in "xyz"[: values_deg_s.shape[1]]], names=["device", "sensor", "axis"]))
    return frame


def _warn(file_values, unit, fs):
    """unit_warnings as the chapter calls it: values as in the file, converted with the declared unit."""
    return unit_warnings(_gyro(file_values * GYRO_UNITS_TO_DEG_S[unit]), fs, source="f.csv", static=True,
                         declared={("d", "gyro"): unit})


def _mems(n=30000, fs=100.0, arw=0.3, bias=(0.5, -0.3, 1.2), seed=0):
    """A MEMS gyro at rest, deg/s: white noise of ``arw`` deg/√h and a bias per axis."""
    sigma = arw / 60.0 * np.sqrt(fs)
    return np.asarray(bias) + sigma * np.random.default_rng(seed).standard_normal((n, len(bias)))


def test_rad_s_written_as_deg_s_is_flagged_with_the_numbers():
    rad = np.radians(_mems())
    (message,) = _warn(rad, "deg/s", 100.0)
    assert "d gyro unit looks wrong" in message and "with unit 'deg/s'" in message
    assert 'if the file is in rad/s, set unit = "rad/s"' in message
    assert re.search(r"in rad/s they would be 0\.(29|30)\d* deg/√h", message), message  # the ARW it was made with
    assert _warn(rad, "rad/s", 100.0) == []


def test_deg_s_written_as_rad_s_is_flagged_by_its_bias():
    degrees = _mems(bias=(0.5, -0.3, 1.2))  # as rad/s the bias would be 69 deg/s
    (message,) = _warn(degrees, "rad/s", 100.0)
    assert 'if the file is in deg/s, set unit = "deg/s"' in message and "|bias| 68.8 deg/s" in message
    assert _warn(degrees, "deg/s", 100.0) == []


def test_deg_h_fog_written_as_deg_s():
    fog = _mems(arw=0.02, bias=(0.001, 0.002, -0.001)) * 3600.0  # a FOG logged in deg/h
    (message,) = _warn(fog, "deg/s", 100.0)
    assert 'set unit = "deg/h"' in message
    assert _warn(fog, "deg/h", 100.0) == []


def test_a_slow_turn_does_not_inflate_the_noise():
    fs, n = 100.0, 30000
    rad = np.radians(_mems(n=n))
    rad[:2000, 2] += np.radians(30.0) * np.sin(np.linspace(0, np.pi, 2000))  # turned by hand for 20 s
    assert _warn(rad, "rad/s", fs) == []
    sigma = white_noise_std(rad)
    np.testing.assert_allclose(sigma, np.radians(0.3 / 60 * 10), rtol=0.05)


def test_evidence_has_every_unit():
    evidence = gyro_unit_evidence(np.radians(_mems()), 100.0)
    assert set(evidence) == set(GYRO_UNITS_TO_DEG_S)
    assert evidence["rad/s"][2] and not evidence["deg/s"][2] and not evidence["deg/h"][2]
    assert evidence["rad/s"][0] == pytest.approx(0.3, rel=0.05)


@pytest.mark.shared
@pytest.mark.slow
def test_real_px4_and_bag_gyros_are_judged_right(shared_data, tmp_path):
    """Both move at first (the PX4 board until about 7 s, the Phidgets turned by hand throughout): the std-based
    check called their correct rad/s wrong; the difference-based noise does not.
    """
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.recording import read_recording

    folder = shared_data / "logformats"
    if not folder.is_dir():
        pytest.skip("logformats not found")
    layouts = {
        "pyulog_sample.ulg": '[layout]\nformat = "ulog"\n[devices.d.gyro]\ncolumns = ["gyro_rad[0]", "gyro_rad[1]", '
                             '"gyro_rad[2]"]\n',
        "phidgets_imu_upside_down.bag": '[layout]\nformat = "rosbag"\n[devices.d.gyro]\ncolumns = '
                                        '["angular_velocity.x", "angular_velocity.y", "angular_velocity.z"]\n',
    }
    for name, text in layouts.items():
        path = tmp_path / "l.toml"
        path.write_text(text + 'unit = "rad/s"\n')
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ImucharWarning)  # the PX4 log's dropouts, reported elsewhere
            run = read_recording(folder / name, load_layout(path))
        assert unit_warnings(run.channels, run.sample_rate_hz, source=name, static=True,
                             declared={("d", "gyro"): "rad/s"}) == []
        file_values = np.radians(run.values("d", "gyro"))
        (message,) = _warn(file_values, "deg/s", run.sample_rate_hz)
        assert 'set unit = "rad/s"' in message
