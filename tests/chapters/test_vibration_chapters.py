"""The vibration chapters (03 sine sweep, 04 random vibration): their glue package, figures and their one notebook.

Three kinds of test:
* the SYNTHETIC replica: detected run edges against the generator's truth;
* ``imuchar_helpers.chapters.vibration`` on small inputs with known answers, and its error paths;
* the notebook executed as each chapter on a short fixture run, its metrics checked against values computed directly
  from the CSV.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.segmentation import Segment
from imuchar_helpers.analysis.vibration import cumulative_angle
from imuchar_helpers.chapters import vibration as vr
from imuchar_helpers.chapters import vibration_views as vv
from imuchar_helpers.chapters.vibration import segments as vsegments
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import Run, find_run, load_manifest
from imuchar_helpers.io.reading import RunData, read_run
from imuchar_helpers.plotting.vibration import plot_raw_rates, plot_row_ranges, plot_running_std_grid
from imuchar_helpers.plotting.vibration_spectra import plot_psd_by_test, plot_sensitivity
from imuchar_helpers.thesis import replica
from imuchar_helpers.thesis import vibration as thesis
from imuchar_helpers.thesis.published import published, vibration_table
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

from conftest import ROOT
from test_device_neutral import thesis_phrases, visible_text

G = STANDARD_GRAVITY_M_S2


# ---------------------------------------------------------------- builders


def make_run(**overrides) -> Run:
    """A manifest entry for a vibration run (paths unused by the functions under test)."""
    fields = dict(id="fixture", title="fixture", csv=Path("fixture.csv"), layout=Path("layout.toml"), kind="sine",
                  devices=None, synthetic=False, thesis=False, datasheets={}, levels=("low", "mid", "high"),
                  levels_grms=(0.1, 0.2, 0.4), vibration_axis="x", segments=())
    fields.update(overrides)
    return Run(**fields)


#: Where the fixture puts its runs: (start, end) in s from the record start, and the quiet time around them.
FIXTURE_RUNS = ((40.0, 110.0), (150.0, 220.0), (260.0, 330.0))
FIXTURE_END_S = 370.0
FIXTURE_LEVELS = (0.1, 0.2, 0.4)
#: Bias sensitivity built into the fixture's gyro x, deg/s per g_rms.
FIXTURE_SENSITIVITY = 0.05


def fixture_signals(devices=("alpha", "beta"), *, seed=3, fs=20.0, t0_s=12.5):
    """Signals of a short vibration record: three runs of 70 s between 40 s quiet stretches.

    Returns (time_s, {device: {"gyro": (n,3) deg/s, "accel": (n,3) g}}). Time steps are
    jittered (50 ± 10 ms); the x accelerometer carries 5 % of the level as white noise in
    the runs; the gyro x bias rises by FIXTURE_SENSITIVITY deg/s per g_rms.
    """
    rng = np.random.default_rng(seed)
    steps = np.clip(rng.normal(1.0 / fs, 0.2 / fs, int(FIXTURE_END_S * fs * 1.2)), 0.02, 0.09)
    time_s = t0_s + np.concatenate([[0.0], np.cumsum(steps)])
    time_s = np.round(time_s[time_s <= t0_s + FIXTURE_END_S] * 1e3) / 1e3
    n = time_s.size
    rel = time_s - t0_s
    level = np.zeros(n)
    for (start, end), g_rms in zip(FIXTURE_RUNS, FIXTURE_LEVELS):
        level[(rel >= start) & (rel < end)] = g_rms
    signals = {}
    for d, device in enumerate(devices):
        noise = 0.01 * (1 + 3 * d)
        gyro = np.column_stack([0.03 + FIXTURE_SENSITIVITY * level, np.full(n, 0.05), np.full(n, -0.01)])
        gyro = gyro + noise * rng.standard_normal((n, 3))
        accel = np.column_stack([np.zeros(n), np.zeros(n), np.ones(n)]) + 3e-4 * rng.standard_normal((n, 3))
        accel[:, 0] += 0.05 * level * rng.standard_normal(n)
        signals[device] = {"gyro": gyro, "accel": accel}
    return time_s, signals


def run_data(time_s, signals) -> RunData:
    """A RunData (gyros deg/s, accelerometers m/s²) straight from fixture_signals."""
    columns, blocks = [], []
    for device, sensors in signals.items():
        for sensor, values in sensors.items():
            blocks.append(values * (G if sensor == "accel" else 1.0))
            columns += [(device, sensor, axis) for axis in "xyz"]
    frame = pd.DataFrame(np.hstack(blocks), columns=pd.MultiIndex.from_tuples(columns))
    return RunData(source=Path("fixture.csv"), time_s=np.asarray(time_s, float), channels=frame,
                   sample_rate_hz=(time_s.size - 1) / (time_s[-1] - time_s[0]), rate_source="mean time step")


def true_edges(t0_s=12.5):
    return [(t0_s + a, t0_s + b) for a, b in FIXTURE_RUNS]


# ---------------------------------------------------------------- the replica


@pytest.fixture(scope="module", params=["sine", "random"])
def replica_record(request, tmp_path_factory):
    """(kind, manifest Run, RunData) of the SYNTHETIC replica, generated if `make data` has not run."""
    kind = request.param
    path = ROOT / "data" / "replica" / f"{kind}.csv"
    if not path.is_file():
        path = tmp_path_factory.mktemp("replica") / f"{kind}.csv"
        replica.generate_vibration(path, kind, seed=2015)
    run = find_run(load_manifest(ROOT / "data" / "runs.toml"), f"replica-{kind}")
    data = read_run(path, load_layout(ROOT / "data" / "layouts" / "testbed36.toml"), devices=("epson", "sbg"))
    return kind, run, data


def test_replica_runs_are_found_within_a_second_of_the_truth_and_named_from_the_levels(replica_record):
    kind, run, data = replica_record
    segmentation = vr.segment_record(data, run)
    plan = replica.vibration_plan(kind)
    assert [s.label for s in segmentation.excitation] == list(run.levels) == [p.label for p in plan]
    for found, true in zip(segmentation.excitation, plan):
        assert abs(found.start_s - true.start_s) < 1.0
        assert abs(found.end_s - true.end_s) < 1.0
    truth = vv.truth_table(segmentation, plan)
    assert np.all(np.abs(truth[["Δ start (s)", "Δ end (s)"]].to_numpy()) < 1.0)
    # both devices' accelerometers agree with each other, too
    agreement = vv.device_agreement_table(segmentation)
    assert np.nanmax(np.abs(agreement[["Δ start (s)", "Δ end (s)"]].to_numpy())) < 1.0
    assert segmentation.levels_grms == dict(zip(run.levels, run.levels_grms))


@pytest.mark.slow
def test_replica_statistics_reproduce_the_published_table_it_was_calibrated_to(replica_record):
    kind, run, data = replica_record
    segmentation = vr.segment_record(data, run)
    stats = vr.statistics_by_test(vr.split_tests(data, segmentation), data.sample_rate_hz)
    comparison = thesis.published_comparison(stats, kind)
    assert len(comparison) == 2 * 3 * 4
    # calibrated over the true edges; the detected ones and the guard bands move the values only a little
    assert comparison["Δ mean"].abs().max() < 1e-3
    assert (comparison["std ratio"] - 1).abs().max() < 0.01


# ---------------------------------------------------------------- segmentation glue


def test_segment_record_uses_the_first_accelerometer_and_cross_checks_the_others():
    time_s, signals = fixture_signals()
    data = run_data(time_s, signals)
    segmentation = vr.segment_record(data, make_run())
    assert segmentation.device == "alpha" and segmentation.axis == "x"
    assert set(segmentation.by_device) == {"alpha", "beta"}
    assert [s.label for s in segmentation.excitation] == ["low", "mid", "high"]
    assert segmentation.levels_grms == {"low": 0.1, "mid": 0.2, "high": 0.4}
    for found, (start, end) in zip(segmentation.excitation, true_edges()):
        assert found.start_s == pytest.approx(start, abs=1.0)
        assert found.end_s == pytest.approx(end, abs=1.0)
    np.testing.assert_allclose(segmentation.accel_g, signals["alpha"]["accel"][:, 0], rtol=1e-12)
    other = vr.segment_record(data, make_run(), device="beta")
    assert other.device == "beta"


def test_segment_record_applies_overrides_and_names_unlabelled_runs_by_position():
    time_s, signals = fixture_signals()
    data = run_data(time_s, signals)
    start, end = true_edges()[1]
    override = {"label": "middle run", "start_s": start + 5.0, "end_s": end - 5.0}
    segmentation = vr.segment_record(data, make_run(levels=(), levels_grms=(), segments=(override,)))
    labels = [s.label for s in segmentation.excitation]
    assert labels == ["run 1", "middle run", "run 3"]
    middle = segmentation.excitation[1]
    assert (middle.start_s, middle.end_s) == (start + 5.0, end - 5.0)
    assert segmentation.levels_grms == {}


def test_levels_are_matched_by_name_first_then_by_position():
    segments = [Segment(0, 1, "b", "excitation"), Segment(2, 3, "a", "excitation")]
    run = make_run(levels=("a", "b"), levels_grms=(0.5, 0.25))
    assert vsegments._levels_by_label(run, segments) == {"b": 0.25, "a": 0.5}
    unnamed = [Segment(0, 1, "run 1", "excitation"), Segment(2, 3, "run 2", "excitation")]
    assert vsegments._levels_by_label(make_run(levels=(), levels_grms=(0.1, 0.2)), unnamed) == {"run 1": 0.1,
                                                                                                "run 2": 0.2}


def test_segment_record_error_paths():
    time_s, signals = fixture_signals(devices=("alpha",))
    data = run_data(time_s, signals)
    with pytest.raises(ImucharError, match="vibration_axis"):
        vr.segment_record(data, make_run(vibration_axis="w"))
    with pytest.raises(ImucharError, match="segmentation_device='nope'"):
        vr.segment_record(data, make_run(), device="nope")
    with pytest.raises(ImucharError, match="levels names 2"):
        vr.segment_record(data, make_run(levels=("a", "b"), levels_grms=(0.1, 0.2)))
    gyro_only = run_data(time_s, {"alpha": {"gyro": signals["alpha"]["gyro"]}})
    with pytest.raises(ImucharError, match="no device .* has an accelerometer"):
        vr.segment_record(gyro_only, make_run())


def test_segments_table_lists_runs_and_quiet_pieces_in_time_order():
    time_s, signals = fixture_signals(devices=("alpha",))
    data = run_data(time_s, signals)
    segmentation = vr.segment_record(data, make_run())
    table = vv.segments_table(segmentation, time_s)
    assert list(table["kind"]) == ["quiescent", "excitation"] * 3 + ["quiescent"]
    assert np.all(np.diff(table["start (s)"]) > 0)
    np.testing.assert_allclose(table["start from record start (s)"], table["start (s)"] - time_s[0])
    assert table.loc["mid", "level (g_rms)"] == 0.2


def test_thesis_row_ranges_on_a_uniform_51_ms_axis():
    step = 0.051
    time_s = 100.0 + step * np.arange(40_000)
    rows = published()["testbed"]["sine_rows"]
    runs = tuple(Segment(100.0 + (a - 1) * step, 100.0 + (b - 1) * step, f"r{i}", "excitation")
                 for i, (a, b) in enumerate(rows))
    fake = vr.RecordSegmentation("alpha", "x", _Result(runs), {}, {}, np.zeros(1))
    table = thesis.thesis_row_ranges(time_s, "sine", fake)
    first, last = rows[0]
    assert table["rows"].iloc[0] == last - first + 1
    assert table["start (s)"].iloc[0] == pytest.approx(100.0 + (first - 1) * step)
    assert table["duration (s)"].iloc[0] == pytest.approx((last - first) * step)
    np.testing.assert_allclose(table[["Δ start (s)", "Δ end (s)"]].to_numpy(), 0.0, atol=1e-9)
    np.testing.assert_allclose(table["fraction of range inside the run"], 1.0)
    spans = thesis.row_range_spans(table)
    assert list(spans) == list(table.index)
    # a file too short for the ranges says so
    short = thesis.thesis_row_ranges(time_s[:5000], "sine")
    assert short["note"].str.contains("beyond the end").all()
    assert thesis.row_range_spans(short) == {}
    assert thesis.thesis_row_ranges(time_s, "static").empty


class _Result:
    """The part of a SegmentationResult that thesis_row_ranges reads."""

    def __init__(self, excitation):
        self.excitation = excitation
        self.quiescent = ()


# ---------------------------------------------------------------- tests and statistics


@pytest.fixture(scope="module")
def fixture_analysis():
    time_s, signals = fixture_signals()
    data = run_data(time_s, signals)
    segmentation = vr.segment_record(data, make_run())
    tests = vr.split_tests(data, segmentation)
    stats = vr.statistics_by_test(tests, data.sample_rate_hz)
    return data, segmentation, tests, stats


def test_split_tests_gives_the_runs_then_a_continuous_quiescent_stitch(fixture_analysis):
    data, segmentation, tests, _ = fixture_analysis
    assert list(tests) == ["low", "mid", "high", "quiescent"]
    quiet = tests["quiescent"]
    inside = np.zeros(len(data), bool)
    for segment in segmentation.quiescent:
        inside |= (data.time_s >= segment.start_s) & (data.time_s <= segment.end_s)
    assert len(quiet.time_s) == inside.sum()
    assert quiet.pieces == len(segmentation.quiescent)
    assert np.max(np.diff(quiet.time_s)) < 0.2, "the stitch has no gaps"
    np.testing.assert_array_equal(quiet.source_time_s, data.time_s[inside])
    mid = tests["mid"]
    assert mid.level_grms == 0.2 and mid.kind == "excitation"
    assert mid.time_s[0] == segmentation.excitation[1].start_s


def test_statistics_match_direct_computation(fixture_analysis):
    data, segmentation, tests, stats = fixture_analysis
    mid = segmentation.excitation[1]
    inside = (data.time_s >= mid.start_s) & (data.time_s <= mid.end_s)
    gyro_x = data.channels[("beta", "gyro", "x")].to_numpy()[inside]
    row = stats[(stats["test"] == "mid") & (stats["device"] == "beta") & (stats["sensor"] == "gyro")
                & (stats["axis"] == "x")].iloc[0]
    assert row["mean"] == pytest.approx(gyro_x.mean(), rel=1e-12)
    assert row["std"] == pytest.approx(gyro_x.std(ddof=1), rel=1e-12)
    assert row["final_angle_deg"] == pytest.approx(cumulative_angle(gyro_x, data.time_s[inside])[-1], rel=1e-9)
    assert np.isnan(row["g_rms"])
    accel = stats[(stats["test"] == "mid") & (stats["device"] == "alpha") & (stats["sensor"] == "accel")
                  & (stats["axis"] == "x")].iloc[0]
    expected = math.hypot(0.05 * 0.2, 3e-4)
    assert accel["g_rms"] == pytest.approx(expected, rel=0.06)
    assert accel["mean"] == pytest.approx(data.channels[("alpha", "accel", "x")].to_numpy()[inside].mean())
    assert np.isnan(accel["final_angle_deg"])
    assert set(stats["test"]) == {"low", "mid", "high", "quiescent"}
    assert len(stats) == 4 * 2 * 2 * 3


def test_rest_bias_angle_of_a_constant_offset_is_offset_times_duration():
    time_s = np.concatenate([[0.0], np.cumsum(np.full(999, 0.05) + 0.01 * np.sin(np.arange(999)))])
    frame = pd.DataFrame({("d", "gyro", a): np.full(1000, 0.2) for a in "xyz"} | {
        ("d", "accel", a): 0.01 * np.sin(np.arange(1000.0)) + (G if a == "z" else 0.0) for a in "xyz"})
    frame.columns = pd.MultiIndex.from_tuples(frame.columns)
    run = vr.VibrationTest("run", "excitation", 0.5, time_s, time_s, frame)
    rest_frame = frame.copy()
    for axis in "xyz":
        rest_frame[("d", "gyro", axis)] = 0.15
    rest = vr.VibrationTest("quiescent", "quiescent", 0.0, time_s, time_s, rest_frame)
    stats = vr.statistics_by_test({"run": run, "quiescent": rest}, 20.0)
    gyro = stats[(stats["test"] == "run") & (stats["sensor"] == "gyro")]
    np.testing.assert_allclose(gyro["final_angle_rest_bias_deg"], 0.05 * (time_s[-1] - time_s[0]), rtol=1e-12)
    np.testing.assert_allclose(gyro["final_angle_deg"], 0.0, atol=1e-12)
    # a sine of amplitude A has an rms of A/√2: 0.01 m/s² is 0.01/G g
    accel = stats[(stats["test"] == "run") & (stats["sensor"] == "accel")]
    np.testing.assert_allclose(accel["g_rms"], 0.01 / G / math.sqrt(2), rtol=0.03)


def test_tables_pivot_the_statistics(fixture_analysis):
    _, _, tests, stats = fixture_analysis
    table = vv.mean_std_table(stats)
    assert list(table.columns.get_level_values(0).unique()) == ["std", "mean"]
    assert list(table.columns.get_level_values(1)[:4]) == ["low", "mid", "high", "quiescent"]
    row = stats[(stats["test"] == "high") & (stats["device"] == "alpha") & (stats["sensor"] == "gyro")
                & (stats["axis"] == "y")].iloc[0]
    assert table.loc[("alpha", "y"), ("std", "high")] == row["std"]
    assert vv.grms_table(stats).shape == (6, 4)
    angles = vv.final_angle_table(stats)
    assert angles.shape == (6, 8)
    assert vv.tests_table(tests).loc["quiescent", "pieces"] == 4


def test_excitation_seen_is_the_quadrature_excess_over_rest(fixture_analysis):
    _, _, _, stats = fixture_analysis
    seen = vv.excitation_seen_table(stats, "x")
    row = seen.loc[("alpha", "high")]
    assert row["excess over quiescent (g_rms)"] == pytest.approx(
        math.sqrt(row["measured (g_rms)"] ** 2 - row["quiescent (g_rms)"] ** 2))
    assert row["excess / commanded"] == pytest.approx(0.05, rel=0.08)
    assert row["commanded (g_rms)"] == 0.4


def test_constant_dt_error_vanishes_in_duration_on_an_exact_50_ms_grid():
    n = 2001
    rng = np.random.default_rng(2)
    rate = 0.03 + 0.01 * rng.standard_normal(n)
    frame = pd.DataFrame({("d", "gyro", a): rate for a in "xyz"})
    frame.columns = pd.MultiIndex.from_tuples(frame.columns)
    exact = 0.05 * np.arange(n)
    slow = 0.051 * np.arange(n)
    table = thesis.constant_dt_error_table({
        "exact": vr.VibrationTest("exact", "excitation", 0.1, exact, exact, frame),
        "slow": vr.VibrationTest("slow", "excitation", 0.1, slow, slow, frame)})
    assert table.loc[("exact", "d", "x"), "duration error (%)"] == pytest.approx(0.0, abs=1e-9)
    assert table.loc[("slow", "d", "x"), "duration error (%)"] == pytest.approx(100 * (0.05 / 0.051 - 1))
    # on the exact grid the rectangle and trapezoid sums differ by half a step of the end samples only
    bound = 0.05 * np.max(np.abs(rate - rate.mean()))
    assert table.loc[("exact", "d", "x"), "max |constant-dt − real| (deg)"] <= bound
    # on a uniform grid the trapezoid of a mean-removed rate ends at ±half the end samples' step
    final = table.loc[("exact", "d", "x"), "final angle, real steps (deg)"]
    assert abs(final) <= bound
    curves, dashed = thesis.angle_comparison_curves({"exact": vr.VibrationTest("exact", "excitation", 0.1, slow, slow,
                                                                            frame)}, "x")
    assert set(curves["exact"]) == {"d x", "d x, dt = 0.05 s"} and dashed == ["d x, dt = 0.05 s"]
    t_const, _ = curves["exact"]["d x, dt = 0.05 s"]
    assert t_const[-1] == pytest.approx(0.05 * (n - 1))


def test_running_std_and_psds_per_test(fixture_analysis):
    data, _, tests, _ = fixture_analysis
    running = {axis: vr.running_std_by_test(tests, axis=axis, window=40, step=10) for axis in "xyz"}
    result = running["x"]["mid"]["alpha"]
    assert result.window == 40 and result.step == 10
    assert result.std.size == (len(tests["mid"].time_s) - 40) // 10 + 1
    summary = vv.running_std_summary(running)
    assert summary.loc[("alpha", "x"), ("median", "mid")] == pytest.approx(float(np.median(result.std)))
    psds = vr.psd_by_test(tests, data.sample_rate_hz, sensor="accel", axis="x")
    assert psds["alpha"]["mid"].unit == "g²/Hz"
    gyro = vr.psd_by_test(tests, data.sample_rate_hz, sensor="gyro", axis="x")
    assert gyro["beta"]["quiescent"].unit == "(deg/s)²/Hz"


# ---------------------------------------------------------------- sensitivity and metrics


def test_sensitivity_recovers_the_built_in_bias_slope(fixture_analysis):
    _, _, _, stats = fixture_analysis
    sens = vr.sensitivity(stats)
    for device in ("alpha", "beta"):
        x = sens[device]["x"]
        assert x.bias.slope == pytest.approx(FIXTURE_SENSITIVITY, abs=4 * x.bias.slope_se)
        assert x.bias.verdict == "distinguishable from zero"
        assert sens[device]["y"].bias.slope == pytest.approx(0.0, abs=4 * sens[device]["y"].bias.slope_se)
    metrics = vr.sensitivity_metrics(sens)
    entry = metrics["alpha"]["x"]
    assert set(entry) >= {"bias_slope_deg_s_per_grms", "bias_slope_se", "std_slope_deg_s_per_grms", "std_slope_se",
                          "verdict"}
    assert entry["bias_slope_deg_s_per_grms"] == sens["alpha"]["x"].bias.slope
    table = vv.sensitivity_table(sens)
    assert table.loc[("alpha", "x"),
                     "bias slope (deg/h per g_rms)"] == pytest.approx(3600 * entry["bias_slope_deg_s_per_grms"])
    points = vr.sensitivity_points(stats)
    base = points[(points["device"] == "alpha") & (points["axis"] == "x") & (points["test"] == "quiescent")]
    assert float(base["d_mean"].iloc[0]) == 0.0 and float(base["level_grms"].iloc[0]) == 0.0
    assert "distinguishable from zero" in vv.sensitivity_sentence(sens, "x")


def test_sensitivity_is_skipped_without_levels(fixture_analysis):
    _, _, _, stats = fixture_analysis
    unlevelled = stats.assign(level_grms=np.where(stats["kind"] == "excitation", np.nan, 0.0))
    assert vr.sensitivity(unlevelled) == {}
    assert "no `levels_grms`" in vv.sensitivity_sentence({}, "x")
    assert vv.sensitivity_table({}).empty


def test_chapter_metrics_have_the_documented_shape(fixture_analysis):
    data, segmentation, _, stats = fixture_analysis
    metrics = vr.chapter_metrics(segmentation, stats, vr.sensitivity(stats), fs=data.sample_rate_hz)
    assert [s["kind"] for s in metrics["segments"]].count("excitation") == 3
    assert all(set(s) == {"label", "kind", "start_s", "end_s"} for s in metrics["segments"])
    mid = metrics["vibration"]["mid"]
    assert set(mid) == {"alpha", "beta"}
    assert "g_rms" in mid["alpha"]["accel"]["x"] and "final_angle_deg" not in mid["alpha"]["accel"]["x"]
    assert "final_angle_deg" in mid["alpha"]["gyro"]["x"] and "g_rms" not in mid["alpha"]["gyro"]["x"]
    assert "quiescent" in metrics["vibration"]
    assert metrics["nyquist_hz"] == pytest.approx(data.sample_rate_hz / 2)
    assert metrics["segmentation"]["device"] == "alpha"
    json.dumps(metrics)  # plain types only


# ---------------------------------------------------------------- the thesis's tables


def _published_stats(kind: str) -> pd.DataFrame:
    key = thesis.THESIS_TABLE[kind]
    labels = published()[key]["levels"]
    rows = []
    for device in ("epson", "sbg"):
        std, mean = vibration_table(key, device, "std"), vibration_table(key, device, "mean")
        for j, label in enumerate(labels):
            for i, axis in enumerate("xyz"):
                rows.append({"test": label, "kind": "quiescent" if label == "quiescent" else "excitation",
                             "level_grms": 0.0, "device": device, "sensor": "gyro", "axis": axis, "unit": "deg/s",
                             "n": 1000, "duration_s": 50.0, "mean": mean[i, j], "std": std[i, j], "n_eff": 500.0,
                             "sem": std[i, j] / math.sqrt(500), "final_angle_deg": 0.0,
                             "final_angle_rest_bias_deg": 0.0, "g_rms": np.nan})
    return pd.DataFrame(rows, columns=list(vr.STAT_COLUMNS))


@pytest.mark.parametrize("kind", ["sine", "random"])
def test_published_comparison_of_the_published_values_is_exact(kind):
    comparison = thesis.published_comparison(_published_stats(kind), kind)
    assert len(comparison) == 24
    np.testing.assert_allclose(comparison["Δ mean"], 0.0, atol=0)
    np.testing.assert_allclose(comparison["std ratio"], 1.0)
    assert (comparison["thesis column"] == comparison.index.get_level_values("test")).all()
    assert thesis.published_comparison(_published_stats(kind), "static").empty


def test_published_comparison_matches_renamed_tests_by_position():
    stats = _published_stats("sine")
    stats["test"] = stats["test"].map({"1/8 g_rms": "a", "1/4 g_rms": "b", "1/2 g_rms": "c", "quiescent": "quiescent"})
    comparison = thesis.published_comparison(stats, "sine")
    assert comparison.loc[("epson", "x", "b"), "thesis column"] == "1/4 g_rms"
    assert comparison.loc[("epson", "x", "b"), "Δ std"] == 0.0


def test_table4_headers_and_its_repeated_quiescent_column_are_reported():
    headers = thesis.published_headers("random")
    assert list(headers["std table headed"][:3]) == ["1/8G", "1/4G", "1/2G"]
    assert list(headers["mean table headed"][:3]) == [".067G", ".48G", ".215G"]
    assert list(headers["the column holds"][:3]) == ["0.67 g_rms", "0.48 g_rms", "0.21 g_rms"]
    sine = thesis.published_headers("sine")
    assert (sine["std table headed"] == sine["the column holds"]).all()
    assert thesis.repeated_quiescent_columns() == {"epson": True, "sbg": True}
    assert "identical to Table 3's" in thesis.repeated_quiescent_sentence()


# ---------------------------------------------------------------- sentences


def test_sentences_carry_the_numbers():
    assert "Nyquist frequency of 10.00 Hz" in vv.nyquist_sentence(20.0, (2.0, 2000.0))
    assert "only 0.4 %" in vv.nyquist_sentence(20.0, (2.0, 2000.0))
    assert "none of that band" in vv.nyquist_sentence(20.0, (20.0, 2000.0))
    assert vv.span_text(4.0, 4.04, ".2g", " %") == "4 %"
    assert vv.span_text(3.0, 5.0, ".0f", " s") == "3–5 s"
    assert vv.span_text(-2.1, -1.7, ".2g") == "-2.1 to -1.7"


def test_summary_and_section_sentences_run_on_the_fixture(fixture_analysis):
    data, segmentation, tests, stats = fixture_analysis
    errors = thesis.constant_dt_error_table(tests)
    seen = vv.excitation_seen_table(stats, "x")
    text = vv.summary_sentences(segmentation, stats, vr.sensitivity(stats), seen, fs=data.sample_rate_hz,
                                band_hz=(2.0, 2000.0))
    assert "0.05 s" in thesis.constant_dt_sentence(errors, "x") and "thesis" not in text
    assert text.count("\n- ") >= 5
    assert "low, mid and high" in text
    assert "alpha" in vv.segmentation_sentence(segmentation, data.time_s)
    assert "n_eff" in vv.standard_error_sentence(stats)
    assert "4 piece(s)" in vv.tests_sentence(tests)


def test_split_tests_without_a_quiet_stretch_fails_with_a_fix():
    time_s, signals = fixture_signals(devices=("alpha",))
    data = run_data(time_s, signals)
    segmentation = vr.segment_record(data, make_run(), guard_s=60.0)
    with pytest.raises(ImucharError, match="no quiet stretch"):
        vr.split_tests(data, segmentation)


# ---------------------------------------------------------------- figures


@pytest.mark.slow
def test_added_figures_draw_what_they_are_given(fixture_analysis):
    data, segmentation, tests, stats = fixture_analysis
    fig = plot_psd_by_test(vr.psd_by_test(tests, data.sample_rate_hz, sensor="accel", axis="x"),
                           nyquist_hz=data.sample_rate_hz / 2, excitation_band_hz=(2.0, 2000.0))
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "PSD (g²/Hz)"
    assert fig.axes[0].get_xlim()[1] >= 2000.0
    assert any("No IMU data above" in t.get_text() for t in fig.axes[0].texts)
    sens = vr.sensitivity(stats)
    fig = plot_sensitivity(vr.sensitivity_points(stats), sens)
    assert len(fig.axes) == 6
    running = {axis: vr.running_std_by_test(tests, axis=axis) for axis in "xyz"}
    fig = plot_running_std_grid(running, unit="deg/s")
    assert len(fig.axes) == 4 * 3
    gyro_runs, _ = vr.raw_by_test(tests, "gyro")
    assert list(gyro_runs["mid"]) == ["beta", "alpha"], "the noisier device is drawn first"
    runs, quiet = vr.raw_by_test(tests, "accel", remove_rest_mean=True)
    np.testing.assert_allclose(quiet["alpha"][1].mean().to_numpy(), 0.0, atol=1e-12)
    fig = plot_raw_rates(runs, quiescent=quiet, unit="g")
    assert fig.get_size_inches()[0] <= 11.5 + 1e-9
    fig = plot_row_ranges(data.time_s, segmentation.accel_g, segmentation.result, {"rows 1–10": (20.0, 60.0)}, unit="g")
    assert len(fig.axes) == 1
    matplotlib.pyplot.close("all")


def test_added_figures_reject_bad_input():
    with pytest.raises(ImucharError, match="non-empty"):
        plot_psd_by_test({}, nyquist_hz=10.0)
    with pytest.raises(ImucharError, match="positive frequency"):
        plot_psd_by_test({"a": {"b": None}}, nyquist_hz=0.0)
    with pytest.raises(ImucharError, match="columns"):
        plot_sensitivity(pd.DataFrame({"device": ["a"]}))
    with pytest.raises(ImucharError, match="non-empty"):
        plot_running_std_grid({}, unit="deg/s")


# ---------------------------------------------------------------- the notebooks, end to end


def test_committed_vibration_notebook_is_clean_and_carries_the_thesis_defaults():
    import nbformat

    nb = nbformat.read(ROOT / "notebooks" / "03_vibration.ipynb", as_version=4)
    nbformat.validate(nb)
    parameters = nb.cells[0]
    assert "parameters" in parameters.metadata.get("tags", [])
    assert "running_std_window: int = 50  #" in parameters.source
    assert "running_std_step: int = 20  #" in parameters.source
    assert "excitation_low_hz: float = 0.0  #" in parameters.source, "0: the kind's own lower edge"
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            assert "$" not in cell.source, "plain Unicode maths: the HTML is rendered without MathJax"
        else:
            assert not cell.outputs and cell.execution_count is None


def test_one_notebook_builds_the_chapter_of_every_vibration_kind():
    from imuchar_helpers.io.manifest import CHAPTERS_BY_KIND, notebook_of

    assert vr.CHAPTER_BY_KIND == {"sine": "03_sine_sweep", "random": "04_random_vibration"}
    for kind, chapter in vr.CHAPTER_BY_KIND.items():
        assert CHAPTERS_BY_KIND[kind] == (chapter,)
        assert notebook_of(chapter) == "03_vibration"
    assert notebook_of("02_allan_variance") == "02_allan_variance"
    names = {p.stem for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert "03_vibration" in names and not names & {"03_sine_sweep", "04_random_vibration"}, "one vibration notebook"


def test_the_kind_decides_the_chapter_its_title_and_its_band(tmp_path):
    for kind, chapter in (("sine", "03_sine_sweep"), ("random", "04_random_vibration")):
        (tmp_path / kind).mkdir()
        manifest, _, _ = write_fixture(tmp_path / kind, ("alpha",), kind=kind)
        assert vr.vibration_chapter(manifest, "vib") == chapter
    assert vv.overview_markdown("sine").startswith("# Chapter 3 — Sine sweep\n\n**Overview.** ")
    assert vv.overview_markdown("random").startswith("# Chapter 4 — Random vibration\n\n**Overview.** ")
    assert "For a **sine sweep** the table drives" in vv.overview_markdown("sine")
    assert "For **random vibration** the table drives" in vv.overview_markdown("random")
    assert vv.overview_markdown("sine").endswith("→ summary.") and vv.overview_markdown("random").endswith("→ summary.")
    assert vr.excitation_band("sine", 0.0, 2000.0) == (2.0, 2000.0)
    assert vr.excitation_band("random", 0.0, 2000.0) == (20.0, 2000.0)
    assert vr.excitation_band("random", 5.0, 500) == (5.0, 500), "the manifest's values as they are"


def test_the_vibration_chapter_of_a_static_run_is_one_clear_line(tmp_path):
    (tmp_path / "runs.toml").write_text('[[runs]]\nid = "s"\ncsv = "run.csv"\n'
                                        'layout = "layout.toml"\nkind = "static"\n')
    with pytest.raises(ImucharError, match="run 's' is a static run; the vibration chapter analyses a sine or random "
                                           "run"):
        vr.vibration_chapter(tmp_path / "runs.toml", "s")


FIXTURE_LAYOUT = """
[layout]
name = "vibfixture"
header = true

[time]
column = "t_ms"
unit = "ms"
"""


def write_fixture(tmp_path, devices, *, kind, levels=True, thesis=False, segments="", options=""):
    """CSV + layout + manifest of a short vibration record; returns (manifest, time_s, signals)."""
    time_s, signals = fixture_signals(devices=devices)
    layout = textwrap.dedent(FIXTURE_LAYOUT)
    columns = {"t_ms": time_s * 1e3}
    for d, device in enumerate(devices):
        gyro_unit, gyro_scale = ("rad/s", math.pi / 180) if d else ("deg/s", 1.0)
        layout += (f'\n[devices.{device}.gyro]\ncolumns = ["{device}_gx", "{device}_gy", "{device}_gz"]\n'
                   f'unit = "{gyro_unit}"\n'
                   f'\n[devices.{device}.accel]\ncolumns = ["{device}_ax", "{device}_ay", "{device}_az"]\nunit = "g"\n')
        for i, axis in enumerate("xyz"):
            columns[f"{device}_g{axis}"] = signals[device]["gyro"][:, i] * gyro_scale
            columns[f"{device}_a{axis}"] = signals[device]["accel"][:, i]
    (tmp_path / "layout.toml").write_text(layout)
    pd.DataFrame(columns).to_csv(tmp_path / "run.csv", index=False, float_format="%.10g")
    level_lines = 'levels = ["low", "mid", "high"]\nlevels_grms = [0.1, 0.2, 0.4]\n' if levels else ""
    manifest = tmp_path / "runs.toml"
    manifest.write_text(
        f'[[runs]]\nid = "vib"\ncsv = "run.csv"\nlayout = "layout.toml"\nkind = "{kind}"\n'
        f'thesis = {"true" if thesis else "false"}\n{level_lines}{segments}{options}'
    )
    return manifest, time_s, signals


def _inside(time_s, segment):
    return (time_s >= segment["start_s"]) & (time_s <= segment["end_s"])


@pytest.mark.notebook
def test_sine_chapter_executes_on_a_two_device_fixture(tmp_path):
    manifest, time_s, signals = write_fixture(tmp_path, ("alpha", "beta"), kind="sine",
                                              options="[runs.vibration]\nguard_s = 8.0\nrunning_std_window = 40\n")
    out = tmp_path / "reports"
    assert run_chapter_ok(manifest, out, "03_sine_sweep")
    metrics = json.loads((out / "vib" / "metrics" / "03_sine_sweep.json").read_text())
    # the manifest's [runs.vibration] options reach the chapter and are recorded
    assert metrics["options"]["03_sine_sweep"]["from_manifest"] == ["guard_s", "running_std_window"]
    assert (metrics["options"]["03_sine_sweep"]["values"]["guard_s"] == 8.0
            and metrics["options"]["03_sine_sweep"]["values"]["running_std_window"] == 40)
    assert metrics["options"]["03_sine_sweep"]["values"]["min_run_s"] == 30.0, "the rest keep the notebook's defaults"
    assert metrics["options"]["03_sine_sweep"]["values"]["excitation_low_hz"] == 2.0, "a sine sweep's own band"
    assert metrics["segmentation"]["guard_s"] == 8.0
    runs = [s for s in metrics["segments"] if s["kind"] == "excitation"]
    assert [s["label"] for s in runs] == ["low", "mid", "high"]
    for found, (start, end) in zip(runs, true_edges()):
        assert found["start_s"] == pytest.approx(start, abs=1.0) and found["end_s"] == pytest.approx(end, abs=1.0)
    # the std of gyro x in run 2, straight from the CSV's values over the reported segment
    mid = _inside(time_s, runs[1])
    beta_x = signals["beta"]["gyro"][mid, 0]  # written in rad/s, read back in deg/s
    entry = metrics["vibration"]["mid"]["beta"]["gyro"]["x"]
    assert entry["std"] == pytest.approx(beta_x.std(ddof=1), rel=1e-6)
    assert entry["mean"] == pytest.approx(beta_x.mean(), rel=1e-6)
    assert entry["final_angle_deg"] == pytest.approx(cumulative_angle(beta_x, time_s[mid])[-1], rel=1e-4, abs=1e-9)
    quiet = np.zeros(time_s.size, bool)
    for segment in metrics["segments"]:
        if segment["kind"] == "quiescent":
            quiet |= _inside(time_s, segment)
    assert metrics["vibration"]["quiescent"]["alpha"]["gyro"]["y"]["std"] == pytest.approx(
        signals["alpha"]["gyro"][quiet, 1].std(ddof=1), rel=1e-6)
    assert metrics["vibration"]["mid"]["alpha"]["accel"]["x"]["g_rms"] == pytest.approx(
        signals["alpha"]["accel"][mid, 0].std(), rel=0.06)
    sensitivity = metrics["sensitivity"]["alpha"]["x"]
    assert sensitivity["bias_slope_deg_s_per_grms"] == pytest.approx(FIXTURE_SENSITIVITY,
                                                                     abs=4 * sensitivity["bias_slope_se"])
    assert sensitivity["verdict"] == "distinguishable from zero"
    assert metrics["timing"]["n_samples"] == time_s.size
    for table in ("segments", "statistics", "gyro_mean_std", "sensitivity", "final_angles", "g_rms"):
        assert (out / "vib" / "tables" / f"03_sine_sweep_{table}.csv").is_file(), table
    page = (out / "vib" / "03_sine_sweep.html").read_text()
    assert "data:image/png;base64" in page
    assert "Chapter 3 — Sine sweep" in page and "Random vibration" not in page
    assert not thesis_phrases(out / "vib" / "03_sine_sweep.ipynb"), thesis_phrases(out / "vib" / "03_sine_sweep.ipynb")


@pytest.mark.notebook
def test_random_chapter_executes_on_one_device_without_levels_and_with_an_override(tmp_path):
    start, end = true_edges()[1]
    override = f'segments = [{{ label = "middle run", start_s = {start + 5.0}, end_s = {end - 5.0} }}]\n'
    manifest, time_s, signals = write_fixture(tmp_path, ("alpha",), kind="random", levels=False, segments=override)
    out = tmp_path / "reports"
    assert run_chapter_ok(manifest, out, "04_random_vibration")
    metrics = json.loads((out / "vib" / "metrics" / "04_random_vibration.json").read_text())
    runs = [s for s in metrics["segments"] if s["kind"] == "excitation"]
    assert [s["label"] for s in runs] == ["run 1", "middle run", "run 3"]
    assert (runs[1]["start_s"], runs[1]["end_s"]) == (start + 5.0, end - 5.0)
    middle = _inside(time_s, runs[1])
    assert metrics["vibration"]["middle run"]["alpha"]["gyro"]["x"]["std"] == pytest.approx(
        signals["alpha"]["gyro"][middle, 0].std(ddof=1), rel=1e-6)
    assert metrics["sensitivity"] == {}
    assert sum(s["kind"] == "quiescent" for s in metrics["segments"]) == 4
    assert metrics["options"]["04_random_vibration"]["values"]["excitation_low_hz"] == 20.0, "random vibration's band"
    page = (out / "vib" / "04_random_vibration.html").read_text()
    assert "Chapter 4 — Random vibration" in page and "Sine sweep" not in page
    assert "not computed" in page
    assert not thesis_phrases(out / "vib" / "04_random_vibration.ipynb"), \
        thesis_phrases(out / "vib" / "04_random_vibration.ipynb")


def run_chapter_ok(manifest, out, chapter) -> bool:
    from imuchar_helpers.pipeline.execute import run_chapter

    ok = run_chapter(manifest, out, "vib", chapter)
    if not ok:
        status = out / "vib"
        details = sorted(p.name for p in status.glob("*"))
        pytest.fail(f"{chapter} failed; see {details} in {status}")
    return ok


def _subset(data: RunData, keep) -> RunData:
    """``data`` with only the (device, sensor, axis) channels in ``keep``, as a layout mapping fewer axes gives it."""
    columns = [c for c in data.channels.columns if c in keep]
    return RunData(source=data.source, time_s=data.time_s, channels=data.channels[columns],
                   sample_rate_hz=data.sample_rate_hz, rate_source=data.rate_source)


@pytest.mark.slow
def test_any_number_of_axes_and_sensors_per_device(fixture_analysis, tmp_path):
    """alpha: gyro x and accel x; beta: gyro x and z, no accelerometer; gamma: an accelerometer only."""
    full, full_segmentation, _, full_stats = fixture_analysis
    time_s, signals = fixture_signals(devices=("alpha", "beta", "gamma"))
    data = _subset(run_data(time_s, signals), {("alpha", "gyro", "x"), ("alpha", "accel", "x"), ("beta", "gyro", "x"),
                                               ("beta", "gyro", "z"), *(("gamma", "accel", a) for a in "xyz")})
    segmentation = vr.segment_record(data, make_run())
    assert set(segmentation.by_device) == {"alpha", "gamma"}, "beta has no accelerometer"
    assert ([(s.start_s, s.end_s) for s in segmentation.excitation]
            == [(s.start_s, s.end_s) for s in full_segmentation.excitation])
    tests = vr.split_tests(data, segmentation)
    stats = vr.statistics_by_test(tests, data.sample_rate_hz)
    channels = set(zip(stats["device"], stats["sensor"], stats["axis"]))
    assert channels == {("alpha", "gyro", "x"), ("alpha", "accel", "x"), ("beta", "gyro", "x"), ("beta", "gyro", "z"),
                        ("gamma", "accel", "x"), ("gamma", "accel", "y"), ("gamma", "accel", "z")}
    # a channel's numbers do not depend on which other channels the layout maps
    key = ["test", "device", "sensor", "axis"]
    mine = stats.set_index(key).loc[("mid", "alpha", "gyro", "x")]
    theirs = full_stats.set_index(key).loc[("mid", "alpha", "gyro", "x")]
    for column in ("mean", "std", "n_eff", "final_angle_deg"):
        assert mine[column] == pytest.approx(theirs[column], rel=1e-12), column
    assert stats.set_index(key).loc[("mid", "alpha", "accel", "x"), "g_rms"] == pytest.approx(
        full_stats.set_index(key).loc[("mid", "alpha", "accel", "x"), "g_rms"], rel=1e-12)
    table = vv.mean_std_table(stats)
    assert list(table.index) == [("alpha", "x"), ("beta", "x"), ("beta", "z")]
    assert vr.sensor_axes(data, "gyro") == ("x", "z")
    running = {axis: vr.running_std_by_test(tests, axis=axis) for axis in vr.sensor_axes(data, "gyro")}
    assert set(running["z"]["mid"]) == {"beta"}
    assert set(vr.angle_curves(tests)["mid"]) == {"alpha x", "beta x", "beta z"}
    assert set(vr.psd_by_test(tests, data.sample_rate_hz, sensor="accel", axis="y")) == {"gamma"}
    sens = vr.sensitivity(stats)
    assert set(sens["beta"]) == {"x", "z"} and set(sens["alpha"]) == {"x"}
    assert "beta has no accelerometer" in vv.left_out_sentence(data, "x")
    text = vv.summary_sentences(segmentation, stats, sens, vv.excitation_seen_table(stats, "x"), fs=data.sample_rate_hz,
                                band_hz=(2.0, 2000.0))
    assert "alpha x gyro" in text and "beta x gyro" in text
    # the figures draw what there is
    gyro_runs, gyro_quiet = vr.raw_by_test(tests, "gyro")
    fig = plot_raw_rates(gyro_runs, quiescent=gyro_quiet, unit="deg/s")
    assert [ax.get_ylabel() for ax in fig.axes[:: len(tests)]] == ["x (deg/s)", "z (deg/s)"]
    plot_running_std_grid(running, unit="deg/s").savefig(tmp_path / "rs.png")
    matplotlib.pyplot.close("all")


def test_a_gyro_without_the_vibrated_axis_and_a_run_without_gyros(fixture_analysis):
    time_s, signals = fixture_signals(devices=("alpha",))
    data = run_data(time_s, signals)
    only_y = _subset(data, {("alpha", "gyro", "y"), ("alpha", "accel", "x")})
    stats = vr.statistics_by_test(vr.split_tests(only_y, vr.segment_record(only_y, make_run())), only_y.sample_rate_hz)
    assert vr.gyro_axis(stats, "x") == "y"
    assert "No gyro of this run carries the vibrated axis x" in vv.left_out_sentence(only_y, "x")
    accel_only = _subset(data, {("alpha", "accel", a) for a in "xyz"})
    segmentation = vr.segment_record(accel_only, make_run())
    stats = vr.statistics_by_test(vr.split_tests(accel_only, segmentation), accel_only.sample_rate_hz)
    assert set(stats["sensor"]) == {"accel"} and vr.sensitivity(stats) == {} and vr.gyro_axis(stats, "x") is None
    assert "no gyro" in vv.left_out_sentence(accel_only, "x")
    text = vv.summary_sentences(segmentation, stats, {}, vv.excitation_seen_table(stats, "x"), fs=20.0,
                                band_hz=(2.0, 2000.0))
    assert "left out: the run has no gyro" in text and "Noise under vibration" not in text
    no_x = _subset(data, {("alpha", "gyro", "x"), ("alpha", "accel", "y")})
    with pytest.raises(ImucharError, match=r"no device .* has an accelerometer on the vibrated axis x "
                                           r"\(accelerometers: alpha accel \(y\)\)"):
        vr.segment_record(no_x, make_run())


@pytest.mark.notebook
def test_the_sine_chapter_through_a_layout_with_fewer_axes(tmp_path):
    """Alpha maps gyro x and accelerometer x; beta maps gyro x and z and no accelerometer."""
    time_s, signals = fixture_signals(devices=("alpha", "beta"))
    columns = {"t_ms": time_s * 1e3, "a_gx": signals["alpha"]["gyro"][:, 0], "a_ax": signals["alpha"]["accel"][:, 0],
               "b_gx": signals["beta"]["gyro"][:, 0], "b_gz": signals["beta"]["gyro"][:, 2]}
    pd.DataFrame(columns).to_csv(tmp_path / "run.csv", index=False, float_format="%.10g")
    (tmp_path / "layout.toml").write_text(textwrap.dedent(FIXTURE_LAYOUT) + textwrap.dedent("""
        [devices.alpha.gyro]
        columns = ["a_gx"]
        unit = "deg/s"
        [devices.alpha.accel]
        columns = ["a_ax"]
        unit = "g"
        [devices.beta.gyro]
        columns = ["b_gx", "b_gz"]
        axes = ["x", "z"]
        unit = "deg/s"
    """))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "vib"\ncsv = "run.csv"\nlayout = "layout.toml"\nkind = "sine"\n'
                        'levels = ["low", "mid", "high"]\nlevels_grms = [0.1, 0.2, 0.4]\n')
    out = tmp_path / "reports"
    assert run_chapter_ok(manifest, out, "03_sine_sweep")
    metrics = json.loads((out / "vib" / "metrics" / "03_sine_sweep.json").read_text())
    assert (set(metrics["vibration"]["mid"]["beta"]["gyro"]) == {"x", "z"}
            and "accel" not in metrics["vibration"]["mid"]["beta"])
    assert set(metrics["vibration"]["mid"]["alpha"]["accel"]) == {"x"}
    assert set(metrics["sensitivity"]["beta"]) == {"x", "z"}
    text = visible_text(out / "vib" / "03_sine_sweep.ipynb")
    assert "beta has no accelerometer" in text and "alpha: gyro (x), accelerometer (x); beta: gyro (x, z)" in text
    assert not thesis_phrases(out / "vib" / "03_sine_sweep.ipynb")
