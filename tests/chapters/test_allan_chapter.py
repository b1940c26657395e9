"""The Allan chapter's glue (allan_report) on cases with known answers, and the notebook on a short fixture."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pandas as pd
import pytest
import yaml

from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.pipeline.execute import run_chapter

from conftest import ROOT, imu_layout, only_sensor

FS = 20.0


def _run(n=72_000, *, seed=3, arw=0.2, bi=6.0):
    """A 1 h, 20 Hz two-sensor device with known gyro ARW (deg/√h) and bias instability (deg/h)."""
    rng = np.random.default_rng(seed)
    columns = {}
    for axis in "xyz":
        columns[("imu", "gyro", axis)] = white_noise(n, FS, arw / 60, rng=rng) + flicker_noise(n, FS, bi / 3600,
                                                                                               rng=rng) + 0.01
        columns[("imu", "accel", axis)] = white_noise(n, FS, 1e-3, rng=rng) + (9.80665 if axis == "z" else 0.0)
    frame = pd.DataFrame(columns)
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["device", "sensor", "axis"])
    return RunData(source=ROOT / "none.csv", time_s=np.arange(n) / FS, channels=frame, sample_rate_hz=FS,
                   rate_source="test")


@pytest.fixture(scope="module")
def analyses():
    data = _run()
    return data, ar.analyse_run(data, taus="octave")


@pytest.mark.slow
def test_terms_recovered_and_reported_in_metrics(analyses):
    data, result = analyses
    metrics = ar.sensor_metrics(result)["devices"]["imu"]
    for axis in "xyz":
        arw = metrics["gyro"][axis]["arw_deg_rt_hr"]
        # 1 h at 20 Hz: N at τ = 1 s has ~7e4 degrees of freedom, so a few % covers the flicker's overlap.
        assert arw["value"] == pytest.approx(0.2, rel=0.06)
        assert arw["lower"] <= arw["value"] <= arw["upper"] and arw["method"]
        entry = metrics["gyro"][axis]
        assert {"arw_deg_rt_hr", "bias_instability_deg_hr", "rrw_deg_hr_rt_hr"} <= set(entry["slope"]) <= set(entry)
        assert entry["arw_deg_rt_hr"]["method"].startswith("selected model")  # the published value is the model's
        assert {"terms", "gauss_markov", "fit_quality", "candidates", "selected_by"} <= set(entry["noise_model"])
        assert {"chi2", "dof", "p_value", "adequate", "misfit_tau_s"} <= set(entry["noise_model"]["fit_quality"])
        assert {"lsb", "unit", "levels", "noise_to_lsb"} <= set(entry["resolution"])
        assert "inflation" in entry["overbound"]
        # 60·N, N = 1e-3 m/s²·√s
        assert metrics["accel"][axis]["vrw_m_s_rt_hr"]["value"] == pytest.approx(0.06, rel=0.05)
        assert metrics["gyro"][axis]["spikes"] == 0
    json.dumps(metrics)  # plain JSON


def test_std_check_is_one_for_white_noise(analyses):
    data, result = analyses
    check = ar.std_arw_check(result, data)
    # With white rate noise dominating the std, 60·σ/√fs equals the Allan ARW (flicker adds a little to σ).
    assert check["implied / Allan"].between(0.97, 1.1).all()


def test_published_terms_are_the_selected_models(analyses):
    """The legacy keys hold the selected model's terms in report units: 60·N, 3600·B for a gyro in deg/s."""
    _, result = analyses
    a = result[("imu", "gyro")]
    for i, axis in enumerate(a.axes):
        model = a.model[i]
        entry = ar.sensor_metrics(result)["devices"]["imu"]["gyro"][axis]
        assert entry["arw_deg_rt_hr"]["value"] == pytest.approx(60 * model.terms["N"].value, rel=1e-12)
        if "B" in model.terms and model.terms["B"].value is not None:
            assert entry["bias_instability_deg_hr"]["value"] == pytest.approx(3600 * model.terms["B"].value, rel=1e-12)
        # 1 h: the floor is known to ~10 %
        assert entry["bias_instability_deg_hr"]["value"] == pytest.approx(6.0, rel=0.35)


@pytest.mark.slow
def test_axis_agnostic_one_and_two_axis_sensors():
    """A one-axis gyro and a two-axis accelerometer go through the same code, with their own axis names."""
    rng = np.random.default_rng(5)
    n = 36_000
    t = np.arange(n) / FS
    gyro = white_noise(n, FS, 0.3 / 60, rng=rng)
    one = ar.analyse_sensor(t, gyro, device="d", sensor="gyro", axes=("z",), taus="octave")
    two = ar.analyse_sensor(t, np.column_stack([white_noise(n, FS, 1e-3, rng=rng) for _ in range(2)]), device="d",
                            sensor="accel", axes=("x", "y"), taus="octave")
    analyses = {("d", "gyro"): one, ("d", "accel"): two}
    metrics = ar.sensor_metrics(analyses)["devices"]["d"]
    assert set(metrics["gyro"]) == {"z"} and set(metrics["accel"]) == {"x", "y"}
    assert metrics["gyro"]["z"]["arw_deg_rt_hr"]["value"] == pytest.approx(0.3, rel=0.08)
    assert list(ar.model_table(analyses, "accel").index.get_level_values("axis")) == ["x", "y"]
    files = ar.device_exports("r", "d", analyses, constant_bias={"gyro": [0.0], "accel": [0.0, 0.0]})
    assert {"exports/d_imu.yaml", "exports/d_imu_overbound.yaml", "exports/d_vins.yaml",
            "exports/d_px4_overbound.params"} <= set(files)
    # MATLAB's objects are three-axis
    assert not any(name.endswith(("gyroparams.m", "accelparams.m")) for name in files)
    assert ar.summary_markdown(analyses, {}).count("fits") == 2


def test_inadequate_model_is_said_in_words(analyses):
    """A model that does not fit: the chapter names the axis, the τ range and the terms not to trust."""
    import dataclasses

    _, result = analyses
    a = result[("imu", "gyro")]
    bad_quality = dataclasses.replace(a.model[0].fit_quality, adequate=False, p_value=1e-6, misfit_tau_s=((50.0, 400.0),
                                                                                                          ))
    bad = dataclasses.replace(a, model=(dataclasses.replace(a.model[0], fit_quality=bad_quality),) + a.model[1:])
    notes = [n for n in ar.adequacy_notes({("imu", "gyro"): bad}) if n.startswith("imu gyro x")]
    assert len(notes) == 1 and "imu gyro x" in notes[0] and "50–400 s" in notes[0] and "Do not trust" in notes[0]
    assert "bias instability B" in notes[0]  # the floor dominates the model at 50–400 s here
    assert ar.distrust(bad.model[0]) == ["B"]
    header = "\n".join(ar.export_header("r", [bad], what=""))
    assert "DO NOT TRUST gyro x: B" in header and "x does NOT fit" in header
    assert "does **not** fit on axis x" in ar.summary_markdown({("imu", "gyro"): bad}, {})


@pytest.mark.slow
def test_slope_and_model_disagreement_is_said_in_words():
    """White angle noise under white rate noise (the replica SBG's make-up): the slope method's N is biased up, the
    model's is not.
    """
    rng = np.random.default_rng(21)
    n = 20 * 3600 * 2
    t = np.arange(n) / FS
    angle = rng.standard_normal((n + 1, 1)) * 0.012  # white angle noise, deg: an ADEV slope of −1
    rate = white_noise(n, FS, 0.16 / 60, rng=rng)[:, None] + np.diff(angle, axis=0) * FS
    a = ar.analyse_sensor(t, rate, device="sbg", sensor="gyro", axes=("x",), taus="dense")
    model_arw = report_terms(a.selected[0])["arw_deg_rt_hr"].value
    slope_arw = report_terms(a.slope[0])["arw_deg_rt_hr"].value
    assert model_arw == pytest.approx(0.16, rel=0.05)
    assert slope_arw > 1.1 * model_arw
    # Here the slope method's lower bound, widened for the neighbouring term's share, still reaches the model's value.
    assert "agrees" in ar.disagreement_markdown({("sbg", "gyro"): a})
    import dataclasses

    n_model = a.selected[0]["N"]
    halved = dataclasses.replace(n_model, value=n_model.value / 2, lower=n_model.value / 2.1, upper=n_model.value / 1.9)
    shifted = dataclasses.replace(a.selected[0], terms={**a.selected[0].terms, "N": halved})
    text = ar.disagreement_markdown({("sbg", "gyro"): dataclasses.replace(a, selected=(shifted,))})
    assert "sbg gyro x" in text and "disagree beyond their bounds" in text and "biases it up" in text


def test_sampling_treatments_differ_only_at_short_tau():
    """Resampling (trapezoid, then interpolation) is a low-pass: it lowers the first τ and leaves long τ alone."""
    rng = np.random.default_rng(1)
    steps = rng.normal(0.051, 0.012, 40_000).clip(0.02)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    effect = ar.sampling_effect(t, rng.standard_normal(t.size), taus_s=(0.05, 10.0, 100.0))
    ratio = effect["index / resample"].to_numpy()
    assert ratio[0] > 1.5  # one step: the resampled curve is pulled down to about half
    np.testing.assert_allclose(ratio[1:], 1.0, rtol=0.03)


@pytest.mark.slow
def test_robust_option_removes_a_spike_from_the_curve():
    data = _run(n=36_000, seed=8)
    values = data.values("imu", "gyro")[:, :1].copy()  # the x axis alone: the one the spike is in
    values[10_000, 0] += 50.0  # one bad sample of 50 deg/s
    plain = ar.analyse_sensor(data.time_s, values, device="imu", sensor="gyro", taus="octave")
    robust = ar.analyse_sensor(data.time_s, values, device="imu", sensor="gyro", taus="octave", robust=True)
    clean = ar.analyse_sensor(data.time_s, data.values("imu", "gyro")[:, :1], device="imu", sensor="gyro",
                              taus="octave")
    assert plain.spikes[0].indices.tolist() == [10_000]
    assert plain.result.adev[0, 0] > 3 * clean.result.adev[0, 0]  # the spike dominates the short-τ curve ...
    np.testing.assert_allclose(robust.result.adev[:, 0], clean.result.adev[:, 0], rtol=0.02)  # ... unless removed


def _fixture(tmp_path, minutes=15, *, clock=1.0, stated_rate_hz=None):
    """A static run at FS; its time column runs ``clock`` times fast, and the layout may state the rate."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    n = int(minutes * 60 * FS)
    rng = np.random.default_rng(11)
    t = np.arange(n) / FS / clock
    gyro = [white_noise(n, FS, 0.2 / 60, rng=rng) + 0.02 for _ in range(3)]
    accel = [white_noise(n, FS, 2e-3, rng=rng) + g for g in (0.0, 0.0, 9.80665)]
    frame = pd.DataFrame({"t_s": t, "gx": gyro[0], "gy": gyro[1], "gz": gyro[2], "ax": accel[0], "ay": accel[1],
                          "az": accel[2]})
    frame.to_csv(tmp_path / "long.csv", index=False, float_format="%.9g")
    (tmp_path / "long.toml").write_text(imu_layout(time_column="t_s", time_unit="s", sample_rate_hz=stated_rate_hz,
                                                   device="epson", gyro_unit="deg/s", accel_unit="m/s^2"))
    (tmp_path / "runs.toml").write_text(textwrap.dedent(f"""
        [[runs]]
        id = "long"
        csv = "long.csv"
        layout = "long.toml"
        kind = "static"
        datasheets = {{ epson = "{ROOT / 'data/datasheets/epson.toml'}" }}
    """))
    return tmp_path / "runs.toml", gyro


@pytest.mark.parametrize("sampling", ["index", "resample"])
@pytest.mark.slow
def test_a_stated_rate_sets_the_tau_axis_and_the_noise_model(tmp_path, sampling):
    """A layout's sample_rate_hz is the Allan deviation's rate, not the time column's (here on a clock 5 % fast)."""
    from imuchar_helpers.chapters.context import load_chapter_run

    manifest, _ = _fixture(tmp_path / "stated", minutes=11, clock=1.05, stated_rate_hz=FS)
    _, _, stated, _ = load_chapter_run(manifest, "long", "02_allan_variance")
    assert stated.rate_source == "layout override" and ar.stated_rate(stated) == FS
    manifest, _ = _fixture(tmp_path / "true", minutes=11)
    _, _, true, _ = load_chapter_run(manifest, "long", "02_allan_variance")
    assert ar.stated_rate(true) is None
    # the gyro alone: the accelerometer's analysis takes the same path and would double the test's time
    a = ar.analyse_run(only_sensor(stated, "gyro"), taus="octave", sampling=sampling)[("epson", "gyro")]
    b = ar.analyse_run(only_sensor(true, "gyro"), taus="octave", sampling=sampling)[("epson", "gyro")]
    assert a.fs_hz == pytest.approx(FS, rel=1e-12)
    assert a.result.tau_s[0] == pytest.approx(1 / FS, rel=1e-9)
    np.testing.assert_allclose(a.result.tau_s, b.result.tau_s, rtol=1e-9)
    np.testing.assert_allclose(a.result.adev, b.result.adev, rtol=1e-4)  # the CSV keeps 9 digits of time
    assert a.model[0].terms["N"].value == pytest.approx(b.model[0].terms["N"].value, rel=1e-4)
    effect = ar.sampling_effect(stated.time_s, stated.values("epson", "gyro"), taus_s=(1.0, 10.0),
                                fs_hz=ar.stated_rate(stated))
    truth = ar.sampling_effect(true.time_s, true.values("epson", "gyro"), taus_s=(1.0, 10.0))
    np.testing.assert_allclose(effect.to_numpy(), truth.to_numpy(), rtol=1e-4)


def test_the_times_are_rescaled_to_the_stated_rate_only_for_resampling():
    rng = np.random.default_rng(4)
    t = 100.0 + np.cumsum(rng.uniform(0.04, 0.06, 1000))  # a jittered clock at about 20 Hz
    index = ar.on_stated_rate(t, 25.0, "index")
    assert np.shares_memory(index, t)  # index sampling reads only the order: a long record is not copied
    scaled = ar.on_stated_rate(t, 25.0, "resample")
    assert scaled[0] == t[0] and (scaled.size - 1) / (scaled[-1] - scaled[0]) == pytest.approx(25.0, rel=1e-12)
    # jitter kept
    np.testing.assert_allclose(np.diff(scaled) / np.diff(t), np.diff(scaled).mean() / np.diff(t).mean(), rtol=1e-9)
    assert np.shares_memory(ar.on_stated_rate(t, None, "resample"), t)  # no stated rate: the times as they are


@pytest.mark.slow
def test_a_stated_rate_without_a_time_column(tmp_path):
    """No time column: the samples sit on the stated rate's grid, and τ starts at one step of it."""
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.reading import read_run

    _fixture(tmp_path, minutes=11)
    (tmp_path / "rate.toml").write_text(imu_layout(time_column=None, sample_rate_hz=12.5, device="epson",
                                                   gyro_unit="deg/s", accel_unit="m/s^2"))
    data = read_run(tmp_path / "long.csv", load_layout(tmp_path / "rate.toml"))
    a = ar.analyse_run(only_sensor(data, "gyro"), taus="octave")[("epson", "gyro")]
    assert a.fs_hz == 12.5 and a.result.tau_s[0] == pytest.approx(1 / 12.5)


@pytest.mark.notebook
def test_allan_chapter_uses_the_layouts_stated_rate(tmp_path):
    """The chapter's metrics and Kalibr export carry the layout's rate, not the 5 %-fast time column's."""
    manifest, _ = _fixture(tmp_path, minutes=11, clock=1.05, stated_rate_hz=FS)
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "long", "02_allan_variance")
    metrics = json.loads((out / "long" / "metrics" / "02_allan_variance.json").read_text())
    assert metrics["allan"]["fs_hz"] == pytest.approx(FS, rel=1e-12)
    assert yaml.safe_load((out / "long" / "exports" / "epson_imu.yaml").read_text())["update_rate"] == pytest.approx(FS)
    effect = pd.read_csv(out / "long" / "tables" / "02_allan_variance_sampling_effect.csv")
    assert effect.iloc[:, 0].tolist() == pytest.approx([0.1, 0.5, 1.0, 10.0, 100.0])


@pytest.mark.notebook
def test_allan_chapter_executes_with_metrics_and_exports(tmp_path):
    manifest, gyro = _fixture(tmp_path)
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "long", "02_allan_variance")
    metrics = json.loads((out / "long" / "metrics" / "02_allan_variance.json").read_text())
    arw = metrics["devices"]["epson"]["gyro"]["x"]["arw_deg_rt_hr"]
    assert arw["value"] == pytest.approx(0.2, rel=0.05)  # 15 min of white noise: N at 1 s has ~1.8e4 EDF
    assert metrics["allan"]["sampling"] == "index"
    imu = yaml.safe_load((out / "long" / "exports" / "epson_imu.yaml").read_text())
    assert imu["gyroscope_noise_density"] == pytest.approx(max(
        metrics["devices"]["epson"]["gyro"][a]["arw_deg_rt_hr"]["value"] for a in "xyz") / 60 * math.pi / 180, rel=1e-5)
    assert imu["update_rate"] == pytest.approx(FS)
    assert "NoiseDensity" in (out / "long" / "exports" / "epson_gyroparams.m").read_text()
    assert "accelparams(" in (out / "long" / "exports" / "epson_accelparams.m").read_text()
    text = (out / "long" / "exports" / "epson_imu.yaml").read_text()
    assert text.startswith("# Run: long.") and "# Model: the selected noise model" in text and "# Fit: gyro: x " in text
    bound = yaml.safe_load((out / "long" / "exports" / "epson_imu_overbound.yaml").read_text())
    assert bound["gyroscope_noise_density"] >= imu["gyroscope_noise_density"]
    assert "noise_model" in metrics["devices"]["epson"]["gyro"]["x"]
    curves = pd.read_csv(out / "long" / "exports" / "allan_gyro.csv")
    assert len(curves) > 10
    # the estimators' exports and the chapter's table of them
    assert metrics["allan"]["filter_rate_hz"] == 0.0
    vins = yaml.safe_load((out / "long" / "exports" / "epson_vins_overbound.yaml").read_text())
    assert set(vins) == {"acc_n", "gyr_n", "acc_w", "gyr_w"}
    table = pd.read_csv(out / "long" / "tables" / "02_allan_variance_filter_exports.csv", dtype=str)
    row = table[(table["device"] == "epson") & (table["field"] == "gyr_n")].iloc[0]
    assert float(row["overbound"]) == pytest.approx(vins["gyr_n"], rel=1e-6)
    assert "1\t1\tEKF2_GYR_NOISE\t" in (out / "long" / "exports" / "epson_px4.params").read_text()
    page = (out / "long" / "02_allan_variance.html").read_text()
    assert page.count("data:image/png;base64") >= 4  # ADEV per sensor and the model figure per device and sensor
    assert "Formula A2" not in page and "0.0486 deg/s" not in page  # not a thesis run: no thesis text


@pytest.mark.notebook
def test_allan_chapter_on_the_real_samsung_recording(phone_chapters):
    """The real 6 h phone record: the chapter runs, and every term its curve resolves is a finite number with bounds."""
    folder = phone_chapters("02_allan_variance")  # executed once per session, shared with test_model_published
    gyro = json.loads((folder / "metrics" / "02_allan_variance.json").read_text())["devices"]["phone"]["gyro"]
    for axis in "xyz":
        arw = gyro[axis]["arw_deg_rt_hr"]
        assert math.isfinite(arw["value"]) and arw["lower"] <= arw["value"] <= arw["upper"]
        assert 1.0 < arw["value"] < 10.0  # a phone gyro: a few deg/√h
        for key in ("bias_instability_deg_hr", "rrw_deg_hr_rt_hr"):
            term = gyro[axis][key]
            assert (term["value"] is None and term["reason"]) or math.isfinite(term["value"])
        # the floor of the curve is in the published model: as bias instability or as a Gauss-Markov bump
        assert gyro[axis]["bias_instability_deg_hr"]["value"] is not None or gyro[axis]["noise_model"]["gauss_markov"]
        assert gyro[axis]["noise_model"]["fit_quality"]["adequate"] in (True, False)


def _legend_labels(fig):
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


def test_model_figure_draws_q_only_where_the_model_resolves_it(analyses):
    from imuchar_helpers.plotting.allan import plot_noise_model

    _, result = analyses
    a = result[("imu", "gyro")]
    fig = plot_noise_model([a.axis(i) for i in range(3)], a.model, a.bound, axes=a.axes, kind="gyro", unit="deg/s",
                           resolved=[a.resolved(i) for i in range(3)])
    labels = _legend_labels(fig)
    assert {"measured σ(τ)", "selected model", "overbound (for filters)", "normalised residual", "±1σ"} <= set(labels)
    assert any(label.startswith("N (−½)") for label in labels)
    assert not any(label.startswith("Q (−1)") for label in labels)  # no white angle noise in this record
    assert len(fig.axes) == 6  # a model panel and a residual panel per axis
    rng = np.random.default_rng(4)
    n = 72_000
    rate = white_noise(n, FS, 0.16 / 60, rng=rng) + np.diff(rng.standard_normal(n + 1) * 0.012) * FS
    q = ar.analyse_sensor(np.arange(n) / FS, rate, device="sbg", sensor="gyro", axes=("x",), taus="dense")
    assert "Q" in q.resolved(0)
    labels = _legend_labels(plot_noise_model([q.axis(0)], q.model, q.bound, axes=q.axes, kind="gyro",
                                             resolved=[q.resolved(0)]))
    assert any(label.startswith("Q (−1)") for label in labels)
    assert "quantization [deg]" in ar.model_table({("sbg", "gyro"): q}, "gyro").columns  # and in the table
