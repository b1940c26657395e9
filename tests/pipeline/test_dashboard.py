"""The front page: verdicts judged with confidence bounds, and tables built from metrics files."""

from __future__ import annotations

import json

from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.metrics import FORMAT_VERSION
from imuchar_helpers.pipeline.dashboard import dashboard, device_comparison, verdict
from imuchar_helpers.pipeline.report import write_index

from conftest import ROOT


def test_verdicts_use_the_whole_interval():
    assert verdict({"value": 0.18, "lower": 0.15, "upper": 0.22}, 0.2) == "consistent with datasheet"
    assert verdict({"value": 0.1, "lower": 0.09, "upper": 0.11}, 0.2) == "better than datasheet (0.50×)"
    assert verdict({"value": 0.5, "lower": 0.45, "upper": 0.55}, 0.2) == "worse than datasheet (2.50×)"
    assert verdict({"value": None, "reason": "no +½ region"}, 0.2) == "not resolved"
    assert verdict({"value": 0.3, "lower": 0.2, "upper": 0.4}, None) == "no datasheet value"
    assert verdict(None, 0.2) == "—"


def test_dashboard_and_device_table_from_metrics(tmp_path):
    runs = load_manifest(ROOT / "data/runs.toml")
    static = next(r for r in runs if r.id == "replica-static")
    sine = next(r for r in runs if r.id == "replica-sine")
    term = {"value": 0.25, "lower": 0.24, "upper": 0.26, "method": "slope", "reason": None}
    def identity(run):  # what merge_metrics adds to the chapters' metrics
        return {"format_version": FORMAT_VERSION, "run_id": run.id, "title": run.title, "kind": run.kind,
                "synthetic": True,
                "source": {"path": "x.csv", "sha256": None}, "chapters": {},
                "provenance": {"git_commit": "unknown", "python": "3", "packages": {}}}

    (tmp_path / static.id).mkdir()
    (tmp_path / static.id / "metrics.json").write_text(json.dumps(identity(static) | {"devices": {"epson": {"gyro": {
        "x": {"bias_deg_s": 0.0355, "std_deg_s": 0.012, "arw_deg_rt_hr": term,
              "bias_instability_deg_hr": {"value": None, "reason": "no flat region"}}}},
        "tilt": {"accel": {"x": {"bias_m_s2": 0.1, "std_m_s2": 0.01}}}}}))
    (tmp_path / sine.id).mkdir()
    (tmp_path / sine.id / "metrics.json").write_text(json.dumps(identity(sine) | {
        "sensitivity": {"epson": {"x": {"bias_slope_deg_s_per_grms": -0.01, "bias_slope_se": 0.02,
                                        "verdict": "not distinguishable from zero"}}},
        "vibration": {"1/8 g_rms": {"epson": {"gyro": {"x": {"std": 0.0116, "mean": 0.0452}}}},
                      "quiescent": {"epson": {"gyro": {"x": {"std": 0.0126, "mean": 0.0444}}}}}}))
    board = dashboard(runs, tmp_path)
    row = board[(board.device == "epson") & (board.axis == "x")].iloc[0]
    assert row["bias"] == "+0.03550 deg/s" and row["sensor"] == "gyro"
    assert "0.25 [0.24, 0.26]" in row["ARW [deg/√h]"] and "datasheet 0.2" in row["ARW [deg/√h]"]
    assert "worse than datasheet (1.25×)" in row["ARW [deg/√h]"]
    assert row["bias instability [deg/h]"].startswith("not resolved")
    assert "sine: -0.01 ± 0.02 (not distinguishable from zero)" in row["vibration sensitivity [deg/s per g_rms]"]
    side = device_comparison(runs, tmp_path)
    assert "epson" in set(side.device)
    vib = side[(side.device == "epson") & (side.run == sine.id)].iloc[0]
    assert vib["largest |bias sensitivity| [deg/s per g_rms]"] == "0.01"
    assert vib["gyro std, mean of axes [deg/s]"] == "0.01260 (quiescent)"
    page = write_index(runs, tmp_path).read_text()
    assert "Dashboard" in page and "0.25 [0.24, 0.26]<br>datasheet 0.2<br>worse than datasheet" in page
    assert "<script" not in page and "<link" not in page, "the front page needs no network"


def test_dashboard_says_whether_the_model_fits_and_shows_accelerometers(tmp_path):
    from imuchar_helpers.pipeline.dashboard import model_fit_summary

    runs = load_manifest(ROOT / "data/runs.toml")
    static = next(r for r in runs if r.id == "replica-static")
    term = {"value": 0.25, "lower": 0.24, "upper": 0.26, "method": "selected model", "reason": None}
    bad = {"fit_quality": {"chi2": 300.0, "dof": 90, "p_value": 1e-9, "adequate": False,
                           "misfit_tau_s": [[7.0, 7.0], [2000.0, 9000.0]]},
           "distrust": ["N", "B"]}
    good = {"fit_quality": {"chi2": 80.0, "dof": 90, "p_value": 0.7, "adequate": True, "misfit_tau_s": []}}
    (tmp_path / static.id).mkdir()
    identity = {"format_version": FORMAT_VERSION, "run_id": static.id, "title": static.title, "kind": static.kind,
                "synthetic": True,
                "source": {"path": "x.csv", "sha256": None}, "chapters": {},
                "provenance": {"git_commit": "unknown", "python": "3", "packages": {}}}
    (tmp_path / static.id / "metrics.json").write_text(json.dumps(identity | {"devices": {"sbg": {
        "gyro": {"x": {"bias_deg_s": 0.01, "std_deg_s": 0.05, "arw_deg_rt_hr": term,
                       "noise_model": bad | {"terms": {}}}},
        "accel": {"x": {"bias_m_s2": 0.03, "std_m_s2": 0.01, "vrw_m_s_rt_hr": term,
                        "noise_model": good | {"terms": {}}}}}}}))
    board = dashboard([static], tmp_path)
    gyro = board[board.sensor == "gyro"].iloc[0]
    accel = board[board.sensor == "accel"].iloc[0]
    assert ("does NOT fit (p = 1e-09) at τ = 7 s, 2e+03–9e+03 s" in gyro["noise model"]
            and "do not trust N, B" in gyro["noise model"])
    assert accel["noise model"] == "fits (p = 0.7)" and accel["VRW [m/s/√h]"].startswith("0.25 [0.24, 0.26]")
    assert accel["bias"] == "+0.03000 m/s²" and accel["ARW [deg/√h]"] == "—"
    assert model_fit_summary([static], tmp_path) == [
        "replica-static, sbg: the noise model does not fit on 1 of 2 axes: gyro x (do not trust N, B)."]
