"""The gyro model's measured set read from a run's metrics (chapters/measured_params.py)."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams
from imuchar_helpers.chapters.measured_params import gyro_params_from_metrics
from imuchar_helpers.errors import ImucharError

FN_HZ = 30.0


def metrics_for(device="epson"):
    def term(value, reason=None):
        return {"value": value, "lower": None if value is None else 0.9 * value,
                "upper": None if value is None else 1.1 * value, "method": "slope-line", "reason": reason}

    axes = {}
    for axis, (bias, arw, bi) in zip("xyz", [(0.0355, 0.071, 8.63), (0.0562, 0.0917, 8.297), (0.0097, 0.0871, 9.72)]):
        axes[axis] = {"bias_deg_s": bias, "std_deg_s": 0.012, "arw_deg_rt_hr": term(arw),
                      "bias_instability_deg_hr": term(bi),
                      "rrw_deg_hr_rt_hr": term(None, "no +1/2 slope region within 5 h")}
    axes["z"]["arw_deg_rt_hr"] = term(None, "no -1/2 slope region")
    return {"devices": {device: {"gyro": axes}}}


def test_from_metrics_reads_values_and_records_switched_off_terms():
    base = GyroParams(range_deg_s=150.0, natural_frequency_hz=FN_HZ)
    params = gyro_params_from_metrics(metrics_for(), "epson", base=base)
    assert params.constant_bias_deg_s == (0.0355, 0.0562, 0.0097)
    assert params.arw_deg_rt_hr == (0.071, 0.0917, 0.0)
    assert params.bias_instability_deg_hr == (8.63, 8.297, 9.72)
    assert params.rrw_deg_hr_rt_hr == (0.0, 0.0, 0.0)
    assert (params.range_deg_s, params.natural_frequency_hz) == (150.0, FN_HZ)
    assert any(n.startswith("z arw_deg_rt_hr off: no -1/2 slope region") for n in params.notes)
    assert sum("rrw_deg_hr_rt_hr off" in n for n in params.notes) == 3
    sim = GyroModel(params).simulate_static(60, 20.0, seed=0)
    assert "rrw" not in sim.components_deg_s
    assert np.all(sim.components_deg_s["white"][:, 2] == 0)


def test_from_metrics_errors():
    with pytest.raises(ImucharError, match="devices present: epson"):
        gyro_params_from_metrics(metrics_for(), "sbg")
    bad = metrics_for()
    bad["devices"]["epson"]["gyro"]["y"]["bias_instability_deg_hr"]["value"] = -1.0
    with pytest.raises(ImucharError, match=r"\['y'\]\['bias_instability_deg_hr'\]\['value'\]"):
        gyro_params_from_metrics(bad, "epson")
    bad = metrics_for()
    del bad["devices"]["epson"]["gyro"]["x"]["arw_deg_rt_hr"]["value"]
    with pytest.raises(ImucharError, match="'value' is a required property"):
        gyro_params_from_metrics(bad, "epson")
    bad = metrics_for()
    del bad["devices"]["epson"]["gyro"]["z"]
    with pytest.raises(ImucharError, match="no axis 'z'"):
        gyro_params_from_metrics(bad, "epson")


def test_from_metrics_reads_every_published_term():
    def axis(gm):
        term = {"value": None, "lower": None, "upper": None, "unit": "u", "method": "m", "reason": "r"}
        return {"bias_deg_s": 0.01, "arw_deg_rt_hr": term | {"value": 2.0},
                "bias_instability_deg_hr": term | {"value": 40.0}, "rrw_deg_hr_rt_hr": term,
                "quantization_deg": term | {"value": 0.003}, "rate_ramp_deg_hr2": term,
                "noise_model": {"terms": {}, "gauss_markov": gm}}
    gm = [{"sigma": 0.0132, "tau_c_s": 14.0, "unit": "deg/s", "lower": {}, "upper": {}}]
    metrics = {"devices": {"d": {"gyro": {"x": axis(gm), "y": axis([]), "z": axis([])}}}}
    params = gyro_params_from_metrics(metrics, "d")
    assert params.gauss_markov == (((0.0132, 14.0),), (), ())
    assert params.quantization_deg == (0.003,) * 3 and params.rrw_deg_hr_rt_hr == (0.0,) * 3
    furlong = axis([{"sigma": 1.0, "tau_c_s": 2.0, "unit": "furlong"}])
    bad = {"devices": {"d": {"gyro": {"x": furlong, "y": axis([]), "z": axis([])}}}}
    with pytest.raises(ImucharError, match=r"\['x'\]\['noise_model'\]\['gauss_markov'\]\[0\] needs sigma, tau_c_s"):
        gyro_params_from_metrics(bad, "d")


def test_the_analysis_builds_the_measured_set_from_plain_values():
    base = GyroParams(range_deg_s=150.0, notes=("datasheet",))
    params = GyroParams.measured(constant_bias_deg_s=(0.1, 0.2, 0.3), arw_deg_rt_hr=0.2,
                                 bias_instability_deg_hr=(6.0, 0.0, 6.0), rrw_deg_hr_rt_hr=0.0,
                                 gauss_markov=(((0.01, 20.0),), (), ()), notes=["y B off"], base=base)
    assert params.constant_bias_deg_s == (0.1, 0.2, 0.3) and params.arw_deg_rt_hr == (0.2,) * 3
    assert params.range_deg_s == 150.0 and params.notes == ("datasheet", "y B off")
    assert params.gauss_markov == (((0.01, 20.0),), (), ())
