"""Chapter 5 (the gyro model): the round trip and its judge, the term demo, the settings, and the notebook.

Known answers: a simulation from known parameters must give those parameters
back within the estimator's bounds (the round trip), the judge must fail a
recovery that misses, and each term alone must follow its IEEE 952 line.
"""

from __future__ import annotations

import json
import math
import textwrap
from dataclasses import replace
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.gyro_model import GyroModel, GyroParams, quantize
from imuchar_helpers.chapters import model as mr
from imuchar_helpers.chapters import model_demos as md
from imuchar_helpers.chapters import model_views as mv
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.datasheets import load_datasheet
from imuchar_helpers.metrics import FORMAT_VERSION
from imuchar_helpers.pipeline.execute import run_chapter
from imuchar_helpers.pipeline.records import write_status
from imuchar_helpers.terms import Term

from conftest import ROOT, imu_layout
from test_device_neutral import thesis_phrases

DATASHEETS = ROOT / "data" / "datasheets"
DEVICES = {"epson": DATASHEETS / "epson.toml", "sbg": DATASHEETS / "sbg_ellipse.toml"}


def datasheet_params(device: str) -> GyroParams:
    return GyroParams.from_datasheet(load_datasheet(DEVICES[device]))


# ============================================================== the judge


@pytest.mark.parametrize(
    ("expected", "term", "passed", "verdict"),
    [
        (0.20, Term(0.201, 0.199, 0.203, "deg/√h", "fit"), True, "inside the bounds"),
        (0.20, Term(0.25, 0.24, 0.26, "deg/√h", "fit"), False, "outside the bounds"),  # deliberately wrong
        (0.20, Term(0.15, 0.14, 0.16, "deg/√h", "fit"), False, "outside the bounds"),
        (6.0, Term(None, None, 7.0, "deg/h", "slope", "no flat region"), True, "not resolved, within the upper bound"),
        (6.0, Term(None, None, 5.0, "deg/h", "slope", "no flat region"), False, "not resolved, upper bound below the "
                                                                                "input"),
        (0.0, Term(None, None, 20.0, "deg/h/√h", "fit", "fitted to zero"), True, "absent, not detected"),
        (0.0, Term(3.0, 1.0, 5.0, "deg/h/√h", "fit"), False, "absent, but detected"),
        (0.0, Term(3.0, 0.0, 5.0, "deg/h/√h", "fit"), True, "inside the bounds"),
    ],
)
def test_judge_passes_and_fails_against_the_bounds(expected, term, passed, verdict):
    assert mr.judge(expected, term) == (passed, verdict)


# ============================================================== the round trip


@pytest.mark.parametrize("device", sorted(DEVICES))
def test_round_trip_of_datasheet_values_passes_on_a_long_record(device):
    """2 h at 20 Hz, five seeds, fit estimator, 95 % bounds: every term comes back.

    Tolerances: on 20 seeds of each device (360 checks) one term fell outside
    its bounds, so the fit's bounds are conservative and the five seeds used
    here all pass. The ARW errors have a standard deviation of about 0.3 %
    per axis, so the mean over 15 axis-records is held to 0.5 % (about 6 σ);
    the bias instability's 2.5–3.5 % per axis to 5 % on the mean (about 5 σ).
    """
    params = datasheet_params(device)
    tables = [
        mr.round_trip_table([mr.simulate_and_recover(params, 7200.0, 20.0, seed=seed, device=device)], estimator="fit")
        for seed in range(5)
    ]
    frame = pd.concat(tables, ignore_index=True)
    assert frame["pass"].all(), frame[~frame["pass"]].to_string()
    arw = frame[frame["term"] == "ARW"]
    assert abs(float((arw["recovered"] / arw["expected"]).mean()) - 1) < 0.005
    bi = frame[frame["term"] == "bias instability"]
    assert abs(float((bi["recovered"] / bi["input"]).mean()) - 1) < 0.05
    rrw = frame[frame["term"] == "RRW"]
    assert (rrw["verdict"] == "absent, not detected").all(), "no RRW was put in, none may be found"


def test_round_trip_expects_the_quantizers_white_noise():
    """The SBG's 16-bit LSB over ±450 deg/s adds an ARW of 60·q/√(12·fs): the recovered ARW is the sum in quadrature.

    q = 900/65536 deg/s, ARW_q = 60·q/√240 = 0.0532 deg/√h, so √(0.16² + ARW_q²) = 0.1686: 5.4 % above the datasheet.
    Judged against the datasheet value alone, the round trip would fail.
    """
    params = datasheet_params("sbg")
    arw_q = mr.quantizer_arw_deg_rt_hr(params.resolution_deg_s, 20.0)
    assert arw_q == pytest.approx(60 * (900 / 2**16) / math.sqrt(240), rel=1e-12)
    sim = mr.simulate_and_recover(params, 7200.0, 20.0, seed=11, device="sbg")
    arw = mr.round_trip_table([sim], estimator="fit").query("term == 'ARW'")
    assert arw["expected"].iloc[0] == pytest.approx(math.hypot(0.16, arw_q), rel=1e-12)
    assert arw["pass"].all()
    assert (arw["recovered"] / arw["input"] - 1).min() > 0.03
    assert not ((arw["lower"] <= arw["input"]) & (arw["input"] <= arw["upper"])).any()


def test_quantizer_noise_variance_is_lsb_squared_over_twelve():
    """Rounding a Gaussian of std 1.2 LSB adds an error of variance q²/12, independent of the input (Widrow)."""
    rng = np.random.default_rng(5)
    lsb = 0.01
    x = 1.2 * lsb * rng.standard_normal(400_000)
    error = quantize(x, lsb) - x
    assert np.var(error) == pytest.approx(lsb**2 / 12, rel=0.01)
    assert abs(np.corrcoef(error, x)[0, 1]) < 0.01


def test_round_trip_marks_a_deliberately_wrong_input_as_failed():
    """Judge a simulation of ARW 0.2 as if 0.3 had been put in: every ARW fails, the untouched terms still pass."""
    params = datasheet_params("epson")
    sim = mr.simulate_and_recover(params, 7200.0, 20.0, seed=3, device="epson")
    wrong = replace(sim, params=replace(params, arw_deg_rt_hr=0.3, bias_instability_deg_hr=(6.0, 6.0, 60.0)))
    table = mr.round_trip_table([wrong], estimator="fit").set_index(["axis", "term"])
    assert not table.loc[(slice(None), "ARW"), "pass"].any()
    assert set(table.loc[(slice(None), "ARW"), "verdict"]) == {"outside the bounds"}
    assert not table.loc[("z", "bias instability"), "pass"]
    assert table.loc[("x", "bias instability"), "pass"] and table.loc[("y", "bias instability"), "pass"]
    summary = mv.round_trip_summary([table.reset_index()])
    assert int(summary["failed"].iloc[0]) == 4
    assert "z bias instability" in summary["failures"].iloc[0]


def test_round_trip_metrics_follow_the_convention(tmp_path):
    params = datasheet_params("epson")
    model = mr.DeviceModel("epson", {"datasheet": params, "measured": params}, "test", {}, np.zeros(3), None)
    sims = {"epson": {s: mr.simulate_and_recover(params, 1800.0, 20.0, seed=i, device="epson", source=s)
                      for i, s in enumerate(mr.SOURCES)}}
    metrics = mr.round_trip_metrics([model], sims, "fit")["epson"]
    assert set(metrics["input"]) == {"datasheet", "measured"}
    assert metrics["input"]["datasheet"]["arw_deg_rt_hr"] == [0.2, 0.2, 0.2]
    for source in mr.SOURCES:
        for axis in "xyz":
            entry = metrics["recovered"][source][axis]
            assert set(entry) == set(mr.TERMS)
            for term in entry.values():
                assert {"value", "lower", "upper", "pass"} <= set(term)
                assert isinstance(term["pass"], bool)
    assert metrics["recovered"] == metrics["recovered_by_estimator"]["fit"]
    json.dumps(metrics, allow_nan=False)  # plain JSON


# ============================================================== one term at a time


def test_each_term_alone_follows_its_ieee_952_line():
    """1 h at 20 Hz: white noise, flicker and RRW alone each read their own coefficient within the Allan bounds."""
    params = GyroParams(arw_deg_rt_hr=0.2, bias_instability_deg_hr=6.0, rrw_deg_hr_rt_hr=20.0, range_deg_s=150.0)
    demo = md.term_by_term(params, 3600.0, 20.0, seed=7, device="test")
    table = demo.table
    assert list(table.index) == ["white noise (ARW)", "flicker (bias instability)", "rate random walk",
                                 "white noise + quantizer", "full model"]
    assert table["theory inside the bounds"].all(), table.to_string()
    assert table.loc["white noise (ARW)", "simulated / theory"] == pytest.approx(1.0, abs=0.02)
    assert table.loc["rate random walk", "simulated / theory"] == pytest.approx(1.0, abs=0.05)
    assert table.loc["flicker (bias instability)",
                     "theory σ (deg/s)"] == pytest.approx(math.sqrt(2 * math.log(2) / math.pi) * 6.0 / 3600, rel=1e-12)
    # the white noise is the same draw with and without the quantizer: only the q²/12 share differs
    ratio = demo.curves["white noise + quantizer"].adev[0] / demo.curves["white noise (ARW)"].adev[0]
    n = 0.2 / 60
    q_share = (2 * 150 / 2**16) ** 2 / 12 / 20.0
    assert ratio == pytest.approx(math.sqrt(1 + q_share / n**2), rel=2e-3)


def test_term_demo_labels_an_rrw_that_is_not_a_device_value():
    demo = md.term_by_term(datasheet_params("epson"), 1800.0, 20.0, seed=1, rrw_deg_hr_rt_hr=10.0,
                           rrw_note="a test value")
    assert "rate random walk" in demo.curves
    assert any("not in this parameter set" in note and "a test value" in note for note in demo.notes)


# ============================================================== settings, seeds, the Allan chapter's file


class _FakeRun:
    source = Path("fake.csv")
    devices = ("epson", "sbg")
    sample_rate_hz = 19.6

    def sensors(self, device):
        return ("gyro", "accel")

    def __len__(self):
        return 19_600


def test_settings_default_to_the_runs_length_and_rate():
    settings = mr.chapter_settings(_FakeRun(), "all", 0.0, 0.0, 2015, "fit")
    assert settings.devices == ("epson", "sbg")
    assert settings.fs_hz == 19.6 and settings.duration_s == pytest.approx(1000.0)
    assert "the run's own length and rate" in settings.sentence()
    chosen = mr.chapter_settings(_FakeRun(), " sbg ", 600.0, 50.0, 0, "slope")
    assert chosen.devices == ("sbg",) and chosen.fs_hz == 50.0 and chosen.duration_s == 600.0
    assert "different τ range" in chosen.sentence()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"devices": "epson,imu"}, "imu not among the run's gyros (epson, sbg)"),
        ({"estimator": "least squares"}, "estimator='least squares' is not known"),
        ({"seed": -1}, "seed=-1 must be a non-negative integer"),
        ({"duration_s": -5.0}, "must be ≥ 0"),
        ({"duration_s": 10.0, "fs_hz": 20.0}, "gives 200 samples"),
    ],
)
def test_settings_errors_name_the_value_and_the_fix(kwargs, message):
    args = {"devices": "all", "duration_s": 0.0, "fs_hz": 0.0, "seed": 1, "estimator": "fit"} | kwargs
    with pytest.raises(ImucharError, match=message.replace("(", r"\(").replace(")", r"\)")):
        mr.chapter_settings(_FakeRun(), **args)


def test_derived_seeds_are_distinct_and_do_not_depend_on_device_order():
    seeds = {(d, s): mr.derived_seed(2015, d, s) for d in ("epson", "sbg", "phone") for s in mr.SOURCES}
    assert len(set(seeds.values())) == len(seeds)
    assert mr.derived_seed(2015, "sbg", "measured") == seeds[("sbg", "measured")]
    assert mr.derived_seed(2016, "sbg", "measured") != seeds[("sbg", "measured")]


def test_measured_metrics_reads_the_allan_chapters_file(tmp_path):
    assert mr.measured_metrics(tmp_path) is None
    (tmp_path / "metrics").mkdir()
    written = {"format_version": FORMAT_VERSION, "devices": {"epson": {"gyro": {"x": {"bias_deg_s": 0.03}}}}}
    (tmp_path / "metrics" / "02_allan_variance.json").write_text(json.dumps(written))
    read = mr.measured_metrics(tmp_path)
    assert read.axis("epson", "gyro", "x").bias == 0.03 and read.to_json() == written
    (tmp_path / "metrics" / "02_allan_variance.json").write_text(json.dumps({"devices": {"epson": {}}}))
    with pytest.raises(ImucharError, match="02_allan_variance.json: no format_version, but this imuchar reads format "
                                           f"{FORMAT_VERSION}"):
        mr.measured_metrics(tmp_path)
    (tmp_path / "metrics" / "02_allan_variance.json").write_text("{not json")
    with pytest.raises(ImucharError, match="02_allan_variance.json: not valid JSON"):
        mr.measured_metrics(tmp_path)


def test_gyroparams_equivalent_is_in_matlab_units():
    p = datasheet_params("epson")
    matlab = mr.gyroparams_equivalent(p)
    deg = math.pi / 180
    assert matlab["NoiseDensity"] == pytest.approx([0.2 / 60 * deg] * 3)
    assert matlab["BiasInstability"] == pytest.approx([6.0 / 3600 * deg] * 3)
    assert matlab["RandomWalk"] == [0.0, 0.0, 0.0]
    assert matlab["MeasurementRange"] == pytest.approx(150 * deg)
    assert matlab["Resolution"] == pytest.approx(300 / 2**16 * deg)
    assert matlab["AxesMisalignment"] == (100 * np.eye(3)).tolist()


# ============================================================== the notebook


FIXTURE_LAYOUT = imu_layout(name="model-fixture", gyro_unit="deg/s")

#: The Allan chapter's values the fixture pretends were measured (deg/√h; BI and RRW not resolved).
FAKE_ARW = (0.21, 0.19, 0.2)


def _write_fixture(tmp_path: Path, *, minutes: float = 10.5, fs: float = 20.0) -> Path:
    """A static 'imu' run written by the gyro model itself (datasheet values plus a bias), with its manifest."""
    n = int(minutes * 60 * fs)
    params = replace(datasheet_params("epson"), constant_bias_deg_s=(0.03, 0.05, 0.01))
    gyro = GyroModel(params).simulate_static(n / fs, fs, seed=99).rate_deg_s
    rng = np.random.default_rng(4)
    accel = np.array([0.0, 0.0, 1.0]) + 2e-4 * rng.standard_normal((n, 3))
    t_ms = np.arange(n) * 1000.0 / fs
    rows = ["t_ms,gx,gy,gz,ax,ay,az"] + [
        f"{t_ms[i]:.3f},{gyro[i, 0]:.8f},{gyro[i, 1]:.8f},{gyro[i, 2]:.8f},"
        f"{accel[i, 0]:.7f},{accel[i, 1]:.7f},{accel[i, 2]:.7f}"
        for i in range(n)
    ]
    (tmp_path / "run.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "layout.toml").write_text(textwrap.dedent(FIXTURE_LAYOUT))
    # the Epson datasheet's values under a neutral name: a user's own device and datasheet
    sheet = DEVICES["epson"].read_text().split("[gyro]", 1)[1].split("[assumptions]", 1)[0]
    (tmp_path / "bench.toml").write_text('[device]\nname = "imu"\nmodel = "bench MEMS IMU"\nsource = "its '
                                         'datasheet"\n\n[gyro]' + sheet)
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent("""
        [[runs]]
        id = "fixture"
        csv = "run.csv"
        layout = "layout.toml"
        kind = "static"
        datasheets = { imu = "bench.toml" }
        [runs.model]
        seed = 7
        estimator = "fit"
    """))
    return manifest


def _fake_allan_metrics(report_dir: Path) -> None:
    unresolved = {"value": None, "lower": None, "upper": 30.0, "method": "slope", "reason": "not resolved (test)"}
    gyro = {
        axis: {
            "arw_deg_rt_hr": {"value": arw, "lower": arw * 0.99, "upper": arw * 1.01, "method": "slope",
                              "reason": None},
            "bias_instability_deg_hr": dict(unresolved),
            "rrw_deg_hr_rt_hr": dict(unresolved),
        }
        for axis, arw in zip("xyz", FAKE_ARW)
    }
    (report_dir / "metrics").mkdir(parents=True)
    allan = {"sampling": "index", "taus": "dense", "robust": False, "fs_hz": 20.0}
    (report_dir / "metrics" / "02_allan_variance.json").write_text(json.dumps({"format_version": FORMAT_VERSION,
                                                                               "devices": {"imu": {"gyro": gyro}},
                                                                               "allan": allan}))


@pytest.mark.notebook
def test_model_chapter_executes_on_a_short_run_and_writes_the_right_numbers(tmp_path):
    manifest = _write_fixture(tmp_path)
    out = tmp_path / "reports"
    _fake_allan_metrics(out / "fixture")  # the build runs chapter 02 first; its file is what chapter 05 reads
    write_status(out / "fixture", "02_allan_variance", "ok")  # and the build runs 05 only after 02 built
    assert run_chapter(manifest, out, "fixture", "05_gyro_model")
    run_dir = out / "fixture"
    metrics = json.loads((run_dir / "metrics" / "05_gyro_model.json").read_text())

    model = metrics["model"]["imu"]
    assert set(model["input"]) == {"datasheet", "measured"}
    assert model["input"]["datasheet"]["arw_deg_rt_hr"] == [0.2, 0.2, 0.2]
    assert model["input"]["measured"]["arw_deg_rt_hr"] == list(FAKE_ARW), "the Allan chapter's values are used"
    assert model["input"]["measured"]["bias_instability_deg_hr"] == [0.0, 0.0, 0.0], "unresolved terms are off"
    assert model["input"]["measured"]["constant_bias_deg_s"] == pytest.approx([0.03, 0.05, 0.01], abs=2e-3)
    assert "Allan chapter's metrics" in model["measured_from"]
    assert model["duration_s"] == pytest.approx(10.5 * 60, rel=1e-3), "duration 0 means the run's own length"
    assert model["fs_hz"] == pytest.approx(20.0, rel=1e-3)
    for source in ("datasheet", "measured"):
        for axis in "xyz":
            arw = model["recovered"][source][axis]["arw_deg_rt_hr"]
            assert arw["pass"], (source, axis, arw)
            assert arw["lower"] <= arw["expected"] <= arw["upper"]
    # The fixture's metrics give no resolution and the run no datasheet LSB: the measured set, like the exports
    # (chapters.exports.export_resolution), carries no quantizer, so the expected ARW is the published one alone.
    measured_x = model["recovered"]["measured"]["x"]["arw_deg_rt_hr"]
    assert measured_x["expected"] == pytest.approx(FAKE_ARW[0], rel=1e-3)

    # not a thesis run: the thesis's Simulink run is neither shown nor computed, and nothing of the thesis is said
    assert "thesis_replication" not in metrics
    assert not thesis_phrases(run_dir / "05_gyro_model.ipynb"), thesis_phrases(run_dir / "05_gyro_model.ipynb")
    assert metrics["options"]["05_gyro_model"]["from_manifest"] == ["estimator", "seed"]
    assert (metrics["options"]["05_gyro_model"]["values"]["seed"] == 7
            and metrics["options"]["05_gyro_model"]["values"]["estimator"] == "fit")

    page = (run_dir / "05_gyro_model.html").read_text()
    assert page.count("data:image/png;base64") >= 6
    assert "not available" not in page, "the Allan chapter's file was there"
    assert (run_dir / "tables" / "05_gyro_model_round_trip.csv").is_file()


def test_committed_model_notebook_is_clean_and_thin():
    nb = nbformat.read(ROOT / "notebooks" / "05_gyro_model.ipynb", as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code)
    assert "parameters" in code[0].metadata.get("tags", [])
    names = [line.split(":")[0] for line in code[0].source.splitlines() if line and not line.startswith("#")]
    assert names == ["manifest", "run_id", "out_dir", "report_dir", "devices", "duration_s", "fs_hz", "seed",
                     "estimator"]
    assert not any("$" in c.source for c in nb.cells if c.cell_type == "markdown"), "no LaTeX: the HTML has no MathJax"


def test_a_malformed_allan_metrics_file_is_reported_by_name(tmp_path):
    from imuchar_helpers.chapters.context import open_chapter

    manifest = _write_fixture(tmp_path, minutes=10.1)
    ctx = open_chapter(manifest, "fixture", tmp_path / "out", "05_gyro_model")
    settings = mr.chapter_settings(ctx.data, "imu", 0.0, 0.0, 1, "fit")
    bad = {"devices": {"imu": {"gyro": {axis: {"arw_deg_rt_hr": {"value": 0.2}} for axis in "xyz"}}}}
    with pytest.raises(ImucharError, match=r"devices\.imu\.gyro\.x has no bias_instability_deg_hr, rrw_deg_hr_rt_hr"):
        mr.device_models(ctx, settings, bad)
    # without the file the chapter measures the terms itself, with the slope method
    (model,) = mr.device_models(ctx, settings, None)
    assert model.sources == ("datasheet", "measured")
    assert "Allan chapter's values are not available" in model.measured_from
    assert model.params["measured"].arw_deg_rt_hr == pytest.approx((0.2, 0.2, 0.2), rel=0.05)
    assert "uniform" in model.grid_note and "used as they are" in model.grid_note


def test_the_measured_curve_treats_timestamps_as_the_allan_chapter_did():
    rng = np.random.default_rng(8)
    time_s = np.cumsum(0.05 + 0.012 * rng.standard_normal(20_000).clip(-3, 3))
    rate = 0.015 * rng.standard_normal((20_000, 3))
    fs = 1 / np.mean(np.diff(time_s))
    index, note_index = mr.measured_adev(time_s, rate, fs, sampling="index")
    resampled, note_resampled = mr.measured_adev(time_s, rate, fs)  # jittered: resampled by default
    assert "as in the Allan chapter" in note_index and "equally spaced" in note_index
    assert "uniform grid first" in note_resampled
    assert index.adev[0, 0] == pytest.approx(0.015, rel=0.03)  # white noise: σ(τ0) is the sample std
    assert resampled.adev[0, 0] < 0.8 * index.adev[0, 0]  # the resampling's averaging at the shortest τ
    with pytest.raises(ImucharError, match="allan.sampling='spline'"):
        mr.measured_adev(time_s, rate, fs, sampling="spline")


def test_a_one_axis_gyro_is_modelled_and_reported_on_its_own_axis():
    from types import SimpleNamespace

    from imuchar_helpers.io.reading import RunData

    fs, n = 20.0, 24_000
    params = replace(datasheet_params("epson"), constant_bias_deg_s=(0.0, 0.0, 0.04))
    rate = GyroModel(params).simulate_static(n / fs, fs, seed=5).rate_deg_s[:, 2]
    channels = pd.DataFrame({("fog", "gyro", "z"): rate})
    channels.columns = pd.MultiIndex.from_tuples(channels.columns, names=["device", "sensor", "axis"])
    data = RunData(source=Path("fog.csv"), time_s=np.arange(n) / fs, channels=channels, sample_rate_hz=fs,
                   rate_source="mean time step")
    ctx = SimpleNamespace(data=data, run=SimpleNamespace(datasheets={}))
    settings = mr.chapter_settings(data, "all", 1200.0, 0.0, 3, "fit")
    (model,) = mr.device_models(ctx, settings, None)
    assert model.axes == ("z",) and model.adev.adev.shape[1] == 1 and set(model.measured_terms) == {"z"}
    assert model.params["measured"].constant_bias_deg_s == pytest.approx((rate.mean(),) * 3)
    assert any("gyro z only" in note for note in model.params["measured"].notes)
    sims = mr.simulate_sources(model, settings)
    table = mr.round_trip_table(list(sims.values()), estimator="fit")
    assert set(table["axis"]) == {"z"} and len(table) == 3
    arw = table[table["term"] == "ARW"].iloc[0]
    assert arw["pass"], arw.to_dict()
    assert list(mv.params_table([model]).columns) == ["z"]
    assert list(mv.gyroparams_table([model]).columns) == ["z"]
    assert list(mv.std_comparison_table([model], {"fog": sims}, data).index) == [("fog", "z")]
    metrics = mr.round_trip_metrics([model], {"fog": sims}, "fit")["fog"]
    assert set(metrics["recovered"]["measured"]) == {"z"}
    assert md.rrw_for_demo(model)[1] in ("the measured value", "") or "z-axis" in md.rrw_for_demo(model)[1]
    import matplotlib

    from imuchar_helpers.plotting.allan import plot_allan
    from imuchar_helpers.plotting.model import plot_round_trip

    fig = plot_allan(mv.overlay_results(model, sims), channel_names=model.axes)
    assert [ax.get_title() for ax in fig.axes if ax.get_title()] == ["z axis"]
    plot_round_trip(table)
    matplotlib.pyplot.close("all")


def test_a_run_without_gyros_is_told_how_to_leave_the_chapter_out():
    from imuchar_helpers.io.reading import RunData

    channels = pd.DataFrame({("acc", "accel", "z"): np.ones(2000)})
    channels.columns = pd.MultiIndex.from_tuples(channels.columns, names=["device", "sensor", "axis"])
    data = RunData(source=Path("acc.csv"), time_s=np.arange(2000) / 20.0, channels=channels, sample_rate_hz=20.0,
                   rate_source="mean time step")
    with pytest.raises(ImucharError, match=r"acc\.csv: the run has no gyro .* chapters = \[\"01_static_bias\", "
                                           r"\"02_allan_variance\"\]"):
        mr.chapter_settings(data, "all", 0.0, 0.0, 1, "fit")


@pytest.mark.parametrize("sampling", [None, "index", "resample"])
def test_a_stated_rate_is_the_measured_curves_rate(sampling):
    """A layout's sample_rate_hz sets the measured Allan curve, whatever the time column says (here 5 % fast)."""
    from types import SimpleNamespace

    from imuchar_helpers.io.reading import RATE_OVERRIDE, RunData

    fs, n = 20.0, 24_000
    rate = GyroModel(datasheet_params("epson")).simulate_static(n / fs, fs, seed=6).rate_deg_s
    channels = pd.DataFrame({("imu", "gyro", axis): rate[:, i] for i, axis in enumerate("xyz")})
    channels.columns = pd.MultiIndex.from_tuples(channels.columns, names=["device", "sensor", "axis"])
    jitter = np.random.default_rng(2).normal(0.0, 1e-3 / fs, n)
    true_time = np.arange(n) / fs + jitter
    curves = []
    for time_s, source in ((true_time / 1.05, RATE_OVERRIDE), (true_time, "mean time step")):
        data = RunData(source=Path("imu.csv"), time_s=time_s, channels=channels, sample_rate_hz=fs, rate_source=source)
        ctx = SimpleNamespace(data=data, run=SimpleNamespace(datasheets={}))
        metrics = None if sampling is None else {"format_version": FORMAT_VERSION, "allan": {"sampling": sampling}}
        (model,) = mr.device_models(ctx, mr.chapter_settings(data, "all", 0.0, 0.0, 3, "fit"), metrics)
        curves.append(model.adev)
    stated, true = curves
    np.testing.assert_allclose(stated.tau_s, true.tau_s, rtol=1e-12)
    # resampling reads the clock: the stated rate rescales it to within its jitter (without it, 22 % off)
    np.testing.assert_allclose(stated.adev, true.adev, rtol=1e-3 if sampling == "resample" else 1e-9)


def _clock(device: str, fs: float, seconds: float, sigma: float, seed: int):
    """One device's record on its own clock (white gyro noise ``sigma`` deg/s)."""
    from imuchar_helpers.io.reading import RunData

    rng = np.random.default_rng(seed)
    n = int(fs * seconds)
    columns = pd.MultiIndex.from_tuples([(device, "gyro", a) for a in "xyz"], names=["device", "sensor", "axis"])
    frame = pd.DataFrame(sigma * rng.standard_normal((n, 3)), columns=columns)
    return RunData(source=Path("two.bag"), time_s=1000.0 + np.arange(n) / fs, channels=frame, sample_rate_hz=fs,
                   rate_source="mean header-stamp step")


def test_a_run_on_two_clocks_simulates_and_measures_each_device_at_its_own_rate():
    from types import SimpleNamespace

    from imuchar_helpers.io.records import RunParts

    data = RunParts((_clock("imu", 20.0, 1200.0, 0.01, 1), _clock("odom", 10.0, 1200.0, 0.02, 2)))
    settings = mr.chapter_settings(data, "all", 0.0, 0.0, 3, "fit")
    assert settings.for_device("imu") == pytest.approx((1200.0, 20.0))
    assert settings.for_device("odom") == pytest.approx((1200.0, 10.0))
    assert "**imu**" in settings.sentence() and "at 10 Hz" in settings.sentence()
    assert mr.chapter_settings(data, "all", 0.0, 5.0, 3, "fit").for_device("odom") == pytest.approx((1200.0, 5.0))
    ctx = SimpleNamespace(data=data, run=SimpleNamespace(datasheets={}))
    imu, odom = mr.device_models(ctx, settings, None)
    assert imu.adev.tau_s[0] == pytest.approx(1 / 20.0) and odom.adev.tau_s[0] == pytest.approx(1 / 10.0)
    # white noise: N = σ/√fs of each device's own rate, in deg/√h
    assert odom.params["measured"].arw_deg_rt_hr[0] == pytest.approx(60 * 0.02 / math.sqrt(10.0), rel=0.1)
    assert imu.params["measured"].arw_deg_rt_hr[0] == pytest.approx(60 * 0.01 / math.sqrt(20.0), rel=0.1)
    table = mv.std_comparison_table([imu, odom], {"imu": {}, "odom": {}}, data)
    implied = table["measured: ARW from std (deg/√h)"]
    assert implied.loc[("odom", "x")] == pytest.approx(60 * 0.02 / math.sqrt(10.0), rel=0.05)
