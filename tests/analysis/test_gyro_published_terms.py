"""The simulator carries every term of the published model: angle quantization Q, Gauss-Markov processes, a rate
ramp.
"""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams
from imuchar_helpers.analysis.noise_model import gauss_markov_avar
from imuchar_helpers.errors import ImucharError

FS = 50.0
PARAMS = GyroParams(arw_deg_rt_hr=0.5, quantization_deg=(0.002, 0.0, 0.0), rate_ramp_deg_hr2=(0.0, 0.0, 30.0),
                    gauss_markov=(((0.01, 20.0),), ((0.02, 3.0), (0.005, 200.0)), ()))


def test_each_term_makes_its_own_allan_variance():
    sim = GyroModel(PARAMS).simulate_static(20_000.0, FS, seed=3)
    result = allan_deviation(np.asarray(sim.rate_deg_s), FS, taus="octave", confidence=0.95)
    short = result.tau_s <= 2_000.0  # a tenth of the record
    for axis in range(3):
        want = np.sqrt(PARAMS.allan_variance(result.tau_s, FS, axis=axis))
        ratio = result.adev[:, axis] / want
        inside = (want >= result.lower[:, axis]) & (want <= result.upper[:, axis])
        # within its own 95 % interval at most points (neighbouring octaves are correlated, so misses come in pairs),
        # and within 10 % up to a hundredth of the record, where the intervals are narrow
        assert inside[short].mean() >= 0.8, (axis, np.round(ratio, 3))
        assert np.all(np.abs(ratio[result.tau_s <= 200.0] - 1.0) < 0.1), (axis, np.round(ratio, 3))
        assert np.median(np.abs(ratio[short] - 1.0)) < 0.03
    # without its Gauss-Markov processes the model is far from the record (the chapter's old measured set)
    bare = np.sqrt(PARAMS.switched_off("gauss_markov").allan_variance(result.tau_s, FS, axis=1))
    assert np.max(np.abs(result.adev[short, 1] / bare[short] - 1.0)) > 0.5
    # the components are there, and each term is the one asked for
    parts = sim.components_deg_s
    assert {"angle_quantization", "gauss_markov", "ramp"} <= set(parts)
    assert np.std(parts["gauss_markov"][:, 0]) == pytest.approx(0.01, rel=0.1)
    ramp = parts["ramp"][:, 2]
    assert (ramp.mean() == pytest.approx(0.0, abs=1e-12)
            and (ramp[-1] - ramp[0]) == pytest.approx(30.0 / 3600**2 * 20_000.0, rel=1e-3))
    # the model's variance is the sum of the IEEE 952 shapes, the Gauss-Markov one the estimator's own closed form
    tau = np.array([0.1, 10.0, 1000.0])
    got = PARAMS.allan_variance(tau, FS, axis=1) - PARAMS.switched_off("gauss_markov").allan_variance(tau, FS, axis=1)
    np.testing.assert_allclose(got, gauss_markov_avar(tau, 0.02, 3.0) + gauss_markov_avar(tau, 0.005, 200.0),
                               rtol=1e-12)


def test_the_streamed_record_is_the_whole_array_one():
    whole = GyroModel(PARAMS).simulate_static(4_000.0, FS, seed=5)
    streamed = GyroModel(PARAMS).simulate_static(4_000.0, FS, seed=5, keep_components=False, stream_above=10_000,
                                                 block_rows=7_777)
    np.testing.assert_array_equal(np.asarray(streamed.rate_deg_s), np.asarray(whole.rate_deg_s))


def test_switching_off_and_the_json_form():
    off = PARAMS.switched_off("angle_quantization", "gauss_markov", "ramp")
    assert (off.quantization_deg == (0.0,) * 3 and off.gauss_markov == ((), (), ())
            and off.rate_ramp_deg_hr2 == (0.0,) * 3)
    assert PARAMS.to_dict()["gauss_markov"] == [[[0.01, 20.0]], [[0.02, 3.0], [0.005, 200.0]], []]


def test_bad_gauss_markov_terms_are_one_clear_line():
    with pytest.raises(ImucharError, match="one tuple of"):
        GyroParams(gauss_markov=(((0.01, 20.0),),))
    with pytest.raises(ImucharError, match="tau_c > 0"):
        GyroParams(gauss_markov=(((0.01, 0.0),), (), ()))
    with pytest.raises(ImucharError, match="pair"):
        GyroParams(gauss_markov=((0.01,), (), ()))


@pytest.mark.parametrize("tau_c", [0.003, 0.02, 1.0])
def test_a_gauss_markov_process_is_averaged_over_each_sample_as_the_closed_form_assumes(tau_c):
    """At τ0 too, and for a τc below the sample interval: the output is the mean rate over each interval."""
    fs = 100.0
    params = GyroParams(gauss_markov=(((0.05, tau_c),), (), ()))
    sim = GyroModel(params).simulate_static(3_000.0, fs, seed=1, axes=("x",))
    result = allan_deviation(np.asarray(sim.rate_deg_s)[:, 0], fs, taus="octave")
    ratio = result.adev / np.sqrt(gauss_markov_avar(result.tau_s, 0.05, tau_c))
    np.testing.assert_allclose(ratio[result.tau_s <= 1.0], 1.0, atol=0.01)
    # the samples' variance is the averaged process's, below σ² by the averaging (σ² exactly only for τc ≫ 1/fs)
    a = 1.0 / (fs * tau_c)
    assert np.var(sim.rate_deg_s) == pytest.approx(2 * 0.05**2 * (a - 1 + np.exp(-a)) / a**2, rel=0.05)
