"""Chapter 1 on any axes: a device may carry a gyro, an accelerometer or both, each with one to three axes."""

from __future__ import annotations

import matplotlib
import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.statistics import bias_std_table, side_by_side
from imuchar_helpers.chapters.narrative import bias_std_sentences
from imuchar_helpers.plotting.static import plot_raw_and_debiased


def _channels(spec: dict, n: int = 2000, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    columns, values = [], []
    for key, (mean, std) in spec.items():
        columns.append(key)
        values.append(mean + std * rng.standard_normal(n))
    frame = pd.DataFrame(np.column_stack(values), columns=pd.MultiIndex.from_tuples(columns, names=["device", "sensor",
                                                                                                    "axis"]))
    return frame


def test_sentences_for_a_one_axis_gyro_an_accelerometer_only_device_and_a_downward_z():
    channels = _channels({
        ("fog", "gyro", "z"): (0.002, 0.0004),
        ("acc", "accel", "x"): (0.01, 0.002), ("acc", "accel", "y"): (-0.02, 0.002), ("acc", "accel",
                                                                                      "z"): (-9.81, 0.003),
        ("tilt", "accel", "x"): (0.3, 0.001),
    })
    table = bias_std_table(channels)
    text = bias_std_sentences(table)
    fog = table.loc[("fog", "gyro", "z")]
    assert f"**fog** gyro: the bias (z axis) is ({fog['bias']:+.5f} deg/s" in text
    assert f"the std is {fog['std']:.5f} deg/s" in text
    acc_z = table.loc[("acc", "accel", "z"), "bias"]
    assert f"the z axis carries gravity and reads {acc_z:+.4f} m/s²" in text and acc_z < 0, "the sign stays"
    assert "**tilt** accelerometer: std is" in text and "no mapped axis carries gravity" in text
    assert "quieter" not in text, "one gyro: nothing to compare"
    frame = side_by_side(table)
    assert list(frame.columns) == ["fog", "acc", "tilt"]
    assert frame.loc[("gyro", "z", "deg/s"), "acc"] == "—" and frame.loc[("accel", "y", "m/s^2"), "tilt"] == "—"
    assert not frame.isna().any().any(), "a sensor a device does not carry is a dash, never NaN"


def test_two_gyros_are_compared_on_the_axes_both_carry():
    channels = _channels({("a", "gyro", "x"): (0.0, 0.01), ("a", "gyro", "y"): (0.0, 0.01),
                          ("b", "gyro", "x"): (0.0, 0.04), ("b", "gyro", "z"): (0.0, 0.5)})
    text = bias_std_sentences(bias_std_table(channels))
    assert "The a gyro is the quieter on x: its mean std is 4.0× lower than the b's." in text


@pytest.mark.parametrize("axes", [("z",), ("x", "y"), ("x", "y", "z")])
def test_the_raw_figure_has_one_row_per_axis(axes):
    t = np.arange(3000) / 20.0
    frame = pd.DataFrame({a: np.random.default_rng(1).standard_normal(t.size) for a in axes})
    fig = plot_raw_and_debiased(t, frame, device="imu", sensor="gyro", unit="deg/s")
    assert len(fig.axes) == 2 * len(axes)
    assert [ax.get_ylabel() for ax in fig.axes[::2]] == [f"gyro {a} [deg/s]" for a in axes]
    matplotlib.pyplot.close("all")


def _handled_then_still(n: int = 20_000, fs: float = 250.0, *, motion_s: float = 5.0, seed: int = 2):
    """A short log that starts with seconds of motion (±100 deg/s) before a still gyro (0.05 ± 0.01 deg/s)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    x = 0.05 + 0.01 * rng.standard_normal(n)
    moving = (t > 1.0) & (t < 1.0 + motion_s)
    x[moving] += 100.0 * np.sin(2 * np.pi * 1.3 * t[moving]) * rng.uniform(0.5, 1.0, moving.sum())
    return t, x, moving


@pytest.mark.parametrize("max_points", [4000, 40_000])  # envelope bins, and a series drawn sample by sample
def test_motion_at_the_start_does_not_set_the_y_limits(max_points):
    from imuchar_helpers.plotting.common import envelope
    from imuchar_helpers.plotting.static import static_limits

    t, x, moving = _handled_then_still()
    tc, lo, hi = envelope(t, x, max_points=max_points)
    limits = static_limits(lo, hi)
    still = x[~moving]
    # the whole static part shows ...
    assert limits is not None and limits.low < still.min() and limits.high > still.max()
    assert limits.high - limits.low < 3 * (still.max() - still.min())  # ... filling the panel
    assert limits.full_low < -50 and limits.full_high > 50
    # only the motion clipped
    assert limits.clipped.any() and np.all((tc[limits.clipped] > 0.9) & (tc[limits.clipped] < 6.1))


def test_a_still_record_keeps_its_whole_range():
    from imuchar_helpers.plotting.common import envelope
    from imuchar_helpers.plotting.static import static_limits

    rng = np.random.default_rng(3)
    t = np.arange(200_000) / 100.0
    drift = 0.02 * np.sin(2 * np.pi * t / t[-1])  # a slow bias drift under the noise is part of the static record
    spiky = 0.05 + 0.01 * rng.standard_normal(t.size) + drift
    spiky[[5_000, 90_000]] += 0.5  # two isolated spikes stay in view
    for series in (0.05 + 0.01 * rng.standard_normal(t.size) + drift, spiky):
        assert static_limits(*envelope(t, series)[1:]) is None


def test_the_figure_shows_the_static_part_and_says_the_motion_is_clipped():
    t, x, moving = _handled_then_still()
    fig = plot_raw_and_debiased(t, x[:, None], device="px4", sensor="gyro", unit="deg/s")
    raw, debiased = fig.axes[0], fig.axes[1]
    low, high = raw.get_ylim()
    assert low < x[~moving].min() and high > x[~moving].max() and high - low < 0.2
    bias = x.mean()
    assert debiased.get_ylim() == pytest.approx((low - bias, high - bias))
    assert "static part; all" in raw.get_title() and "static part; all" in debiased.get_title()
    assert any("clipped" in text.get_text() for text in raw.get_legend().get_texts())
    still = plot_raw_and_debiased(t[~moving], x[~moving][:, None], device="px4", sensor="gyro", unit="deg/s")
    assert "static part" not in still.axes[0].get_title()
    matplotlib.pyplot.close("all")


def test_the_still_part_names_the_sensors_the_detector_watched():
    from pathlib import Path

    from imuchar_helpers.analysis.stillness import StillThresholds
    from imuchar_helpers.chapters.still import select_still
    from imuchar_helpers.io.reading import RunData

    n, fs = 6000, 100.0
    both = _channels({("imu", "gyro", "x"): (0.1, 0.01), ("imu", "accel", "z"): (9.81, 0.005)}, n=n)
    words = {}
    for name, channels in {"both": both, "gyro": both.loc[:, both.columns.get_level_values("sensor") == "gyro"],
                           "accel": both.loc[:, both.columns.get_level_values("sensor") == "accel"]}.items():
        data = RunData(source=Path(f"{name}.csv"), time_s=np.arange(n) / fs, channels=channels, sample_rate_hz=fs,
                       rate_source="time column")
        words[name] = select_still(data, still="auto", thresholds=StillThresholds(), source=name).why
    assert "where neither the gyro nor the accelerometer moved beyond the thresholds" in words["both"]
    assert "where the gyro did not move beyond the thresholds" in words["gyro"], words["gyro"]
    assert "where the accelerometer did not move beyond the thresholds" in words["accel"], words["accel"]
