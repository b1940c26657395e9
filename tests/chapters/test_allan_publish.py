"""Chapter 2's publishing rules: grid-independent terms, publish = "slope", fit_tau_s, the model's trust in metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.chapter_options import chapter_options

FS = 20.0


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(19)
    n = int(0.3 * 3600 * FS)
    rate = white_noise(n, FS, 0.3 / 60, rng=rng) + flicker_noise(n, FS, 10.0 / 3600, rng=rng)
    return np.arange(n) / FS, rate


def _published(analysis):
    return {k: (t.value, t.lower, t.upper) for k, t in report_terms(analysis.selected[0]).items()}


@pytest.mark.slow
def test_dense_octave_and_a_users_grid_publish_the_same_terms(record):
    t, rate = record
    dense = ar.analyse_sensor(t, rate, device="imu", sensor="gyro", taus="dense")
    octave = ar.analyse_sensor(t, rate, device="imu", sensor="gyro", taus="octave")
    mine = ar.analyse_sensor(t, rate, device="imu", sensor="gyro", taus=[0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0])
    assert _published(dense) == _published(octave) == _published(mine)
    assert octave.result.tau_s.size != dense.result.tau_s.size
    residuals = octave.model[0].fit_quality.normalised_residuals
    assert residuals.size == octave.result.tau_s.size  # the panel follows the grid shown


def test_publish_slope_and_fit_range_are_stated_in_metrics(record):
    t, rate = record
    analysis = ar.analyse_sensor(t, rate, device="imu", sensor="gyro", publish="slope", fit_tau_s=(0.5, 100.0))
    model = analysis.model[0]
    assert model.tau_range_s[0] >= 0.5 and model.tau_range_s[1] <= 100.0
    report = report_terms(analysis.selected[0])
    assert report["arw_deg_rt_hr"].method.startswith("slope method, published because the manifest sets publish")
    entry = ar.sensor_metrics({("imu", "gyro"): analysis})["devices"]["imu"]["gyro"]["x"]
    assert entry["noise_model"]["published"] == {"source": "slope", "reason": 'the manifest sets publish = "slope"',
                                                 "publish": "slope", "fit_tau_s": [0.5, 100.0]}
    assert entry["noise_model"]["trust"]["level"] in ("fits", "approximate", "misfit")
    json.dumps(entry)
    assert any("slope method's readings" in note for note in ar.publish_notes({("imu", "gyro"): analysis}))
    with pytest.raises(ImucharError, match="publish"):
        ar.analyse_sensor(t, rate, device="imu", sensor="gyro", publish="fit")
    with pytest.raises(ImucharError, match="fit_tau_s"):
        ar.analyse_sensor(t, rate, device="imu", sensor="gyro", fit_tau_s=(10.0, 1.0))


def test_manifest_options_publish_and_fit_tau_s():
    entry = {"allan": {"publish": "slope", "fit_tau_s": [0.1, 1000]}}
    out = chapter_options(entry, ("02_allan_variance",), source="runs.toml", where="run x")
    assert out["allan"] == {"publish": "slope", "fit_tau_s": [0.1, 1000.0]}
    with pytest.raises(ImucharError, match="publish"):
        chapter_options({"allan": {"publish": "fit"}}, ("02_allan_variance",), source="runs.toml", where="run x")
    with pytest.raises(ImucharError, match="fit_tau_s"):
        chapter_options({"allan": {"fit_tau_s": [5, 1]}}, ("02_allan_variance",), source="runs.toml", where="run x")
