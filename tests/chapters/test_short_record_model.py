"""A short record's published model is the one its curve supports, and the model drawn stays in the curve's band
(issue 20, the PX4 log's 62 s still span): white noise N alone where the curve follows −½, nothing drawn through the
sensor's own filter below it or the unresolved longer-τ terms above it, and every export written, marked so.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal

from conftest import ULOG_COMBINED_LAYOUT

FS = 250.0
N_TRUE = 0.0035  # deg/√s


def _px4_like(seed: int, seconds: float = 62.0, up: int = 8, cutoff_hz: float = 20.0, K: float = 0.0016):
    """A still gyro made the way a PX4's is: white rate noise at 8× the output rate through a 2nd-order Butterworth
    low-pass, decimated to 250 Hz, plus a rate random walk K (deg/s/√s) and a bias: 62 s, as the ULog's still span.
    """
    rng = np.random.default_rng(seed)
    n, fast = int(seconds * FS), FS * up
    sos = scipy.signal.butter(2, cutoff_hz, fs=fast, output="sos")
    white = N_TRUE * np.sqrt(fast) * rng.standard_normal((n * up + 2000, 3))
    rate = scipy.signal.sosfilt(sos, white, axis=0)[2000::up][:n]
    rate += np.cumsum(K / np.sqrt(FS) * rng.standard_normal((n, 3)), axis=0)
    return np.arange(n) / FS, rate + np.array([0.1, -0.2, 0.3])


def _inside_band(analysis, i: int) -> tuple[int, int]:
    """(points of the model's fitted range where the drawn model leaves the curve's band, points in the range)."""
    one, model = analysis.axis(i), analysis.model[i]
    low, high = model.tau_range_s
    keep = (one.tau_s >= low * (1 - 1e-9)) & (one.tau_s <= high * (1 + 1e-9))
    drawn = model.adev(one.tau_s[keep])
    return int(np.sum((drawn < one.lower[keep]) | (drawn > one.upper[keep]))), int(keep.sum())


def _check_published_is_drawn(analysis) -> None:
    for i, axis in enumerate(analysis.axes):
        outside, points = _inside_band(analysis, i)
        assert points >= 5 and outside == 0, (axis, outside, points)
        # The model drawn is the model published: its terms are exactly the resolved ones.
        assert set(analysis.model[i].terms) == analysis.resolved(i) == {"N"}, axis
        assert analysis.white_region(i) is not None
        for symbol in "BKR":
            term = analysis.selected[i][symbol]
            assert not term.resolved and "record does not resolve" in term.reason
        # The overbound for filters still bounds the whole fitted curve, the longer-τ rise included.
        one, bound, region = analysis.axis(i), analysis.bound[i], analysis.white_region(i)
        low, high = region.selection_tau_s
        keep = (one.tau_s >= low * (1 - 1e-9)) & (one.tau_s <= high * (1 + 1e-9))
        assert bound.tau_range_s == pytest.approx(region.selection_tau_s)
        assert np.all(bound.adev(one.tau_s[keep]) >= one.upper[keep] * (1 - 1e-6)), axis


@pytest.mark.slow
def test_a_px4_like_short_record_publishes_and_draws_white_noise_inside_its_band():
    from imuchar_helpers.chapters import allan as ar

    time_s, values = _px4_like(3)
    analysis = ar.analyse_sensor(time_s, values, device="px4", sensor="gyro")
    _check_published_is_drawn(analysis)
    for i in range(3):
        region, N = analysis.white_region(i), analysis.selected[i]["N"]
        assert abs(N.value / N_TRUE - 1.0) < 0.15, (i, N)
        assert region.filter_below and region.above_last > 0  # the filter below the span, the random walk above it
    notes = ar.warnings_markdown({("px4", "gyro"): analysis})
    assert "the sensor's own low-pass filter and decimation" in notes and "does not resolve" in notes
    files = ar.device_exports("r", "px4", {("px4", "gyro"): analysis}, constant_bias={"gyro": values.mean(axis=0)})
    assert "exports/px4_gyroparams.m" in files and "exports/px4_not_exported.txt" not in files
    assert "% SHORT RECORD (62 s)" in files["exports/px4_gyroparams.m"]
    metrics = ar.sensor_metrics({("px4", "gyro"): analysis})["devices"]["px4"]["gyro"]["x"]["noise_model"]
    assert metrics["short_record"]["white_tau_s"] == list(analysis.model[0].tau_range_s)


@pytest.mark.slow
def test_a_long_record_keeps_the_selected_model():
    from imuchar_helpers.analysis.allan import allan_deviation
    from imuchar_helpers.analysis.noise_model import fit_selected_model
    from imuchar_helpers.chapters.short_record import short_record_model

    time_s, values = _px4_like(1, seconds=62.0)
    one = allan_deviation(values[:, 0], FS, taus="dense", noise_model="auto")
    model = fit_selected_model(one, fs=FS)
    assert short_record_model(model, one, fs=FS, rate_unit="deg/s", duration_s=3600.0) == (model, None)


@pytest.mark.slow
def test_no_white_span_keeps_the_selection_and_says_so():
    from imuchar_helpers.analysis.allan import allan_deviation
    from imuchar_helpers.analysis.noise_model import fit_selected_model, fit_white_noise

    rng = np.random.default_rng(2)
    walk = np.cumsum(0.01 / np.sqrt(FS) * rng.standard_normal(int(60 * FS)))  # a random walk alone: slope +½
    one = allan_deviation(walk, FS, taus="dense", noise_model="auto")
    assert fit_white_noise(one, fit_selected_model(one, fs=FS), fs=FS) is None


@pytest.mark.shared
@pytest.mark.slow
def test_the_real_ulog_still_span_publishes_what_its_curve_supports(shared_data, tmp_path):
    from imuchar_helpers.chapters import allan as ar
    from imuchar_helpers.chapters.context import load_chapter_still

    path = shared_data / "logformats" / "pyulog_sample.ulg"
    if not path.exists():
        pytest.skip(f"{path} not found")
    (tmp_path / "layout.toml").write_text(ULOG_COMBINED_LAYOUT.format(device="px4", extra='topic = "sensor_combined"'))
    manifest = tmp_path / "runs.toml"
    manifest.write_text(f'[[runs]]\nid = "r"\ncsv = {json.dumps(str(path))}\nlayout = "layout.toml"\nkind = "static"\n'
                        'still = "auto"\n')
    data = load_chapter_still(manifest, "r", "02_allan_variance")[2]
    analyses = ar.analyse_run(data)
    for analysis in analyses.values():
        _check_published_is_drawn(analysis)
    bias = {sensor: data.values("px4", sensor).mean(axis=0) for sensor in data.sensors("px4")}
    files = ar.device_exports("r", "px4", analyses, constant_bias=bias)
    for name in ("gyroparams.m", "accelparams.m", "imu.yaml", "px4.params", "ardupilot.param"):
        assert "SHORT RECORD (" in files[f"exports/px4_{name}"], name
    assert "exports/px4_not_exported.txt" not in files
    gyro = analyses[("px4", "gyro")]
    for i in range(3):  # the PX4's own filter below the span: the chapter says so rather than draw through it
        assert gyro.white_region(i).filter_below
        assert 0.18 < gyro.selected[i]["N"].value * 60 < 0.26  # ARW, deg/√h
