"""Tests of imuchar_helpers.analysis.segmentation on synthetic vibration records."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imuchar_helpers.analysis.segmentation import (
    Segment,
    find_segments,
    running_rms,
    segment_mask,
    stitch,
)
from imuchar_helpers.errors import ImucharError

LEVELS = ["1/8 g_rms", "1/4 g_rms", "1/2 g_rms"]
TRUE_RUNS = [(200.0, 608.0), (900.0, 1308.0), (1600.0, 2008.0)]


def vibration_record(seed=0, quiet_std=0.01, run_stds=(0.03, 0.05, 0.1), runs=TRUE_RUNS, total_s=2300.0,
                     knock=True, offset=0.0196):
    """A thesis-like record: ~20 Hz polling (51 ± 12 ms), three runs, a start-up knock 20 s before each."""
    rng = np.random.default_rng(seed)
    steps = np.clip(rng.normal(0.051, 0.012, int(total_s / 0.03)), 0.01, None)
    t = np.cumsum(steps)
    t = t[t < total_s]
    x = offset + quiet_std * rng.standard_normal(t.size)
    for (start, end), std in zip(runs, run_stds):
        inside = (t >= start) & (t <= end)
        x[inside] += np.sqrt(std**2 - quiet_std**2) * rng.standard_normal(inside.sum())
        if knock:
            hit = (t >= start - 20) & (t <= start - 19)
            x[hit] += 0.3 * rng.standard_normal(hit.sum())
    return t, x


@pytest.fixture(scope="module")
def record():
    return vibration_record()


@pytest.fixture(scope="module")
def result(record):
    t, x = record
    return find_segments(x, t, levels=LEVELS)


# ---------------------------------------------------------------- analytic / synthetic cases


def test_finds_the_three_runs_within_a_second(result):
    assert [s.label for s in result.excitation] == LEVELS
    assert all(s.kind == "excitation" for s in result.excitation)
    for segment, (start, end) in zip(result.excitation, TRUE_RUNS):
        assert abs(segment.start_s - start) < 1.0
        assert abs(segment.end_s - end) < 1.0
        assert segment.duration_s == pytest.approx(408.0, abs=2.0)


def test_knocks_are_bursts_not_runs_and_stay_out_of_the_quiet_stretches(result):
    assert len(result.bursts) == 3
    for (start, end), (run_start, _) in zip(result.bursts, TRUE_RUNS):
        assert run_start - 22 < start < end < run_start - 17
    for quiet in result.quiescent:
        assert quiet.kind == "quiescent"
        for start, end in list(result.bursts) + [(s.start_s, s.end_s) for s in result.excitation]:
            # every quiet stretch keeps the guard band from every run and burst
            assert quiet.end_s < start - result.guard_s + 0.1 or quiet.start_s > end + result.guard_s - 0.1


def test_quiescent_stretches_cover_the_downtime(result):
    labels = [s.label for s in result.quiescent]
    assert labels == ["quiescent 1", "quiescent 2", "quiescent 3", "quiescent 4"]
    total = sum(s.duration_s for s in result.quiescent)
    # 2300 s minus 3 × 408 s of runs, minus 10 s guards around 3 runs and 3 knocks (~12 s each)
    expected = 2300 - 3 * 408 - 3 * 20 - 3 * 22
    assert total == pytest.approx(expected, abs=10)
    assert result.quiescent[0].start_s < 1.0 and result.quiescent[-1].end_s > 2299.0


def test_threshold_sits_between_quiet_and_the_weakest_run(result, record):
    t, x = record
    assert result.quiet_level == pytest.approx(0.01, rel=0.1)
    assert 0.01 < result.threshold < 0.03
    assert result.running_rms.shape == t.shape
    assert "MAD" in result.threshold_source


def test_low_contrast_edges_are_still_close():
    # runs only twice the quiet std: the change-point edge is statistically
    # limited to ~1.5 s at 20 Hz (see the module docstring)
    t, x = vibration_record(seed=3, run_stds=(0.02, 0.02, 0.02), knock=False)
    found = find_segments(x, t)
    assert len(found.excitation) == 3
    for segment, (start, end) in zip(found.excitation, TRUE_RUNS):
        assert abs(segment.start_s - start) < 1.6 and abs(segment.end_s - end) < 1.6


def test_edges_are_refined_beyond_the_threshold_crossing(record, result):
    t, _ = record
    rms, threshold = result.running_rms, result.threshold
    coarse, refined = [], []
    for segment, (start, end) in zip(result.excitation, TRUE_RUNS):
        # the raw crossings of a centred 2 s window come up to a window early / late
        near_start = np.flatnonzero((t > start - 10) & (rms > threshold))[0]
        near_end = np.flatnonzero((t < end + 10) & (rms > threshold))[-1]
        coarse += [abs(t[near_start] - start), abs(t[near_end] - end)]
        refined += [abs(segment.start_s - start), abs(segment.end_s - end)]
    assert np.mean(refined) < 0.5 * np.mean(coarse)
    assert max(refined) < 0.5


def test_running_rms_matches_a_direct_computation():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.03, 0.07, 400))
    x = rng.standard_normal(400) + 5.0
    fast = running_rms(x, t, window_s=1.0)
    slow = [np.std(x[np.abs(t - ti) <= 0.5]) for ti in t]
    np.testing.assert_allclose(fast, slow, rtol=1e-9)


def test_no_excitation_gives_one_quiet_stretch():
    t, x = vibration_record(run_stds=(), runs=(), knock=False, total_s=600)
    found = find_segments(x, t)
    assert found.excitation == () and found.bursts == ()
    assert len(found.quiescent) == 1 and found.quiescent[0].duration_s == pytest.approx(t[-1] - t[0])


def test_constant_signal_has_no_runs():
    t = np.arange(0.0, 300.0, 0.05)
    found = find_segments(np.full(t.size, 9.81), t)
    assert found.excitation == () and len(found.quiescent) == 1


def test_user_threshold_is_used(record):
    t, x = record
    found = find_segments(x, t, threshold=0.04)
    assert found.threshold_source == "user" and found.threshold == 0.04
    assert len(found.excitation) == 2  # the 1/8-level run (0.03) is below it


# ---------------------------------------------------------------- levels and overrides


def test_level_count_mismatch_names_both_counts_and_the_fix(record):
    t, x = record
    with pytest.raises(ImucharError) as info:
        find_segments(x, t, levels=["0.67 g_rms", "0.48 g_rms"])
    message = str(info.value)
    assert "found 3 excitation runs" in message and "names 2" in message and "overrides" in message
    assert "\n" not in message


def test_override_replaces_a_detected_run_by_time(record):
    t, x = record
    overrides = [{"label": "1/4 g_rms (manifest)", "start_s": 905.0, "end_s": 1300.0}]
    found = find_segments(x, t, levels=["1/8 g_rms", "1/4 g_rms (manifest)", "1/2 g_rms"], overrides=overrides)
    run = found.excitation[1]
    assert (run.start_s, run.end_s, run.label) == (905.0, 1300.0, "1/4 g_rms (manifest)")
    assert found.overridden == ("1/4 g_rms (manifest)",)
    # the part of the real run outside the override is not taken for quiet
    for quiet in found.quiescent:
        assert not (quiet.start_s < 1305.0 and quiet.end_s > 900.0)


def test_override_can_add_a_run_and_split_a_merged_one(record):
    t, x = record
    overrides = [
        {"label": "a", "start_s": 200.0, "end_s": 400.0},
        {"label": "b", "start_s": 400.5, "end_s": 608.0},
        {"label": "extra", "start_s": 700.0, "end_s": 800.0},
    ]
    found = find_segments(x, t, overrides=overrides)
    assert [s.label for s in found.excitation] == ["a", "b", "extra", "run 4", "run 5"]


@pytest.mark.parametrize(
    "overrides, message",
    [
        ([{"label": "x", "start_s": 10.0}], "lacks \\['end_s'\\]"),
        ([{"label": "x", "start_s": 50.0, "end_s": 10.0}], "start_s=50.0 >= end_s=10.0"),
        ([{"label": "x", "start_s": 5000.0, "end_s": 6000.0}], "outside the record"),
        ([{"label": "x", "start_s": 10.0, "end_s": 60.0}, {"label": "y", "start_s": 50.0, "end_s": 90.0}], "overlap"),
        (["not a dict"], "not a mapping"),
        ([{"label": "x", "start_s": "soon", "end_s": 60.0}], "non-numeric"),
    ],
)
def test_bad_overrides_raise(record, overrides, message):
    t, x = record
    with pytest.raises(ImucharError, match=message):
        find_segments(x, t, overrides=overrides)


@pytest.mark.parametrize(
    "accel, time_s, kwargs, message",
    [
        ([1.0, np.nan, 2.0, 3.0], [0.0, 0.05, 0.1, 0.15], {}, "NaN or infinite at t = 0.05"),
        ([1.0, 2.0, 3.0, 4.0], [0.0, 0.1, 0.1, 0.2], {}, "does not increase at t = 0.1"),
        ([1.0, 2.0, 3.0], [0.0, 0.1], {}, "3 samples but time_s has 2"),
        (np.ones(100), np.arange(100) * 0.05, {"window_s": 0.05}, "fewer than 2 samples"),
        (np.ones((10, 2)), np.arange(10.0), {}, "1-D"),
        (np.ones(100), np.arange(100) * 0.05, {"guard_s": -1}, "guard_s=-1"),
    ],
)
def test_bad_input_raises(accel, time_s, kwargs, message):
    with pytest.raises(ImucharError, match=message):
        find_segments(accel, time_s, **kwargs)


# ---------------------------------------------------------------- properties


record_parameters = st.fixed_dictionaries(
    {
        "seed": st.integers(0, 10_000),
        "start": st.floats(60.0, 150.0),
        "duration": st.floats(40.0, 120.0),
        "std": st.floats(0.03, 0.2),
    }
)


def small_record(p):
    runs = [(p["start"], p["start"] + p["duration"])]
    return vibration_record(seed=p["seed"], run_stds=(p["std"],), runs=runs, total_s=400.0, knock=False)


@settings(max_examples=25, deadline=None)
@given(record_parameters, st.floats(-1e5, 1e5))
def test_shifting_the_time_origin_shifts_every_boundary(p, offset):
    t, x = small_record(p)
    base = find_segments(x, t, min_duration_s=20.0)
    moved = find_segments(x, t + offset, min_duration_s=20.0)
    assert len(base.excitation) == len(moved.excitation) == 1
    assert len(base.quiescent) == len(moved.quiescent)
    tolerance = 1e-9 * (abs(offset) + 400.0)
    for a, b in zip(base.segments, moved.segments):
        assert (a.label, a.kind) == (b.label, b.kind)
        assert b.start_s == pytest.approx(a.start_s + offset, abs=tolerance)
        assert b.end_s == pytest.approx(a.end_s + offset, abs=tolerance)
    assert moved.threshold == pytest.approx(base.threshold, rel=1e-9)


@settings(max_examples=20, deadline=None)
@given(record_parameters, st.floats(1e-3, 1e3))
def test_the_unit_of_the_accelerometer_does_not_matter(p, gain):
    t, x = small_record(p)
    base = find_segments(x, t, min_duration_s=20.0)
    scaled = find_segments(gain * x, t, min_duration_s=20.0)
    assert [(s.start_s, s.end_s) for s in base.segments] == [(s.start_s, s.end_s) for s in scaled.segments]
    assert scaled.threshold == pytest.approx(gain * base.threshold, rel=1e-6)


# ---------------------------------------------------------------- masks and the quiescent stitch


def test_segment_mask_selects_inclusive_spans():
    t = np.arange(10.0)
    mask = segment_mask(t, [Segment(2.0, 4.0, "a", "quiescent"), Segment(7.0, 7.0, "b", "quiescent")])
    np.testing.assert_array_equal(np.flatnonzero(mask), [2, 3, 4, 7])
    assert not segment_mask(t, []).any()


def test_stitch_joins_pieces_on_a_continuous_axis(result, record):
    t, x = record
    frame = pd.DataFrame({"accel_x": x, "gyro_x": 2 * x}, index=np.arange(t.size) + 1000)
    stitched = stitch(frame, t, result.quiescent)
    mask = segment_mask(t, result.quiescent)
    assert isinstance(stitched.values, pd.DataFrame) and list(stitched.values.index[:2]) == [0, 1]
    np.testing.assert_array_equal(stitched.values.accel_x.to_numpy(), x[mask])
    np.testing.assert_array_equal(stitched.source_time_s, t[mask])
    steps = np.diff(stitched.time_s)
    assert steps.min() > 0 and steps.max() < 0.2  # no minutes-long gaps left
    assert stitched.time_s[-1] - stitched.time_s[0] == pytest.approx(
        sum(s.duration_s for s in result.quiescent), abs=1.0
    )
    assert list(dict.fromkeys(stitched.segment_label)) == [s.label for s in result.quiescent]
    array = stitch(x, t, list(reversed(result.quiescent)))  # order of the list does not matter
    np.testing.assert_array_equal(array.values, x[mask])


def test_stitch_errors():
    t = np.arange(10.0)
    with pytest.raises(ImucharError, match="overlap"):
        stitch(t, t, [Segment(1.0, 5.0, "a", "quiescent"), Segment(4.0, 8.0, "b", "quiescent")])
    with pytest.raises(ImucharError, match="no segments"):
        stitch(t, t, [])
    with pytest.raises(ImucharError, match="none of the segments"):
        stitch(t, t, [Segment(100.0, 200.0, "a", "quiescent")])
    with pytest.raises(ImucharError, match="9 rows"):
        stitch(t[:9], t, [Segment(1.0, 5.0, "a", "quiescent")])


def test_results_serialise_to_plain_json(result):
    record = result.to_dict()
    assert json.loads(json.dumps(record)) == record
    assert record["excitation"][0]["label"] == "1/8 g_rms"
    assert type(record["threshold"]) is float and type(record["excitation"][0]["start_s"]) is float
    assert Segment(1.0, 3.5, "q", "quiescent").to_dict()["duration_s"] == 2.5
