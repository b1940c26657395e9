"""The thesis's part of the vibration chapters (3 and 4): its Tables 3 and 4, row ranges and constant step.

The published numbers (:mod:`imuchar_helpers.thesis.published`) beside a vibration run's results; a notebook shows
each part under ``if ctx.plugin_part("thesis", key):``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.vibration import cumulative_angle, cumulative_angle_constant_dt
from imuchar_helpers.chapters.context import axes_in
from imuchar_helpers.chapters.vibration import QUIESCENT_LABEL, RecordSegmentation, VibrationTest, angle_curves
from imuchar_helpers.chapters.vibration_views import join_words, span_text
from imuchar_helpers.thesis.notes import note
from imuchar_helpers.thesis.published import DEVICES, published, vibration_table
from imuchar_helpers.units import AXES

#: The thesis's assumed constant step for its integrated cumulative sum, s.
THESIS_DT_S = 0.05
#: Which published table and which testbed row ranges belong to which kind of run.
THESIS_TABLE = {"sine": "table3", "random": "table4"}
THESIS_ROWS = {"sine": "sine_rows", "random": "random_rows"}

#: The legend of the row-range figure's bars.
ROW_RANGES_LABEL = "thesis row ranges on this file"


def thesis_row_ranges(time_s, kind: str, segmentation: RecordSegmentation | None = None) -> pd.DataFrame:
    """Where the thesis's hard-coded row ranges fall on this file's time axis.

    The thesis code cut the runs as 1-based, inclusive row ranges (recorded under
    ``[testbed]`` in ``thesis/data/published.toml``). This maps each range to the
    times of its first and last row here, and, with a segmentation, compares
    them with the run found from the data in the same position.

    Parameters
    ----------
    time_s : array_like
        Sample times of the record, s.
    kind : {"sine", "random"}
        Which ranges.
    segmentation : RecordSegmentation, optional

    Returns
    -------
    pandas.DataFrame
        One row per range: row count, the times of its first and last row
        (``start (s)``, ``end (s)``, file clock), its duration, and against the detected run the
        start and end offsets and the fraction of the range that lies inside
        the run (1 = all of it). Empty when ``kind`` has no ranges.
    """
    if kind not in THESIS_ROWS:
        return pd.DataFrame()
    t = np.asarray(time_s, float)
    ranges = published()["testbed"][THESIS_ROWS[kind]]
    runs = segmentation.excitation if segmentation is not None else ()
    rows = []
    for i, (first, last) in enumerate(ranges):
        row = {"range": f"rows {first}–{last}", "rows": last - first + 1}
        if last > t.size:
            row.update({"note": f"beyond the end of this file ({t.size} rows)"})
            rows.append(row)
            continue
        start, end = float(t[first - 1]), float(t[last - 1])
        row.update({"start (s)": start, "end (s)": end, "duration (s)": end - start})
        if i < len(runs):
            run = runs[i]
            inside = max(0.0, min(end, run.end_s) - max(start, run.start_s))
            row.update({"detected run": run.label, "Δ start (s)": start - run.start_s, "Δ end (s)": end - run.end_s,
                        "fraction of range inside the run": inside / (end - start) if end > start else np.nan,
                        "fraction of the run covered": inside / run.duration_s if run.duration_s > 0 else np.nan})
        row["note"] = ""
        rows.append(row)
    return pd.DataFrame(rows).set_index("range")


def row_range_spans(rows: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """Range name -> (start_s, end_s) from :func:`thesis_row_ranges` (ranges beyond the file left out)."""
    if rows.empty or "start (s)" not in rows:
        return {}
    return {name: (float(r["start (s)"]), float(r["end (s)"])) for name, r in rows.iterrows()
            if np.isfinite(r["start (s)"])}


def row_range_sentence(rows: pd.DataFrame, time_s, kind: str, synthetic: bool) -> str:
    """What the thesis's row ranges mean on this file."""
    if rows.empty:
        return "_The thesis gives no row ranges for this kind of test._"
    if "start (s)" not in rows or rows["start (s)"].isna().all():
        return (f"The thesis's row ranges reach beyond the end of this file ({np.asarray(time_s).size} rows); "
                "they cannot apply to it.")
    step_ms = 1e3 * float(np.mean(np.diff(np.asarray(time_s, float))))
    durations = rows["duration (s)"].dropna()
    parts = [
        f"Each of the thesis's {kind} row ranges holds {int(rows['rows'].iloc[0]):,} rows; at this file's mean step of "
        f"{step_ms:.1f} ms that is {span_text(durations.min(), durations.max(), '.0f', ' s')}"
    ]
    if "Δ start (s)" in rows:
        worst_start = float(np.nanmax(np.abs(rows["Δ start (s)"])))
        worst_end = float(np.nanmax(np.abs(rows["Δ end (s)"])))
        inside = float(np.nanmin(rows["fraction of range inside the run"]))
        covered = float(np.nanmin(rows["fraction of the run covered"]))
        parts.append(
            f". Laid on this file, the ranges start up to {worst_start:.0f} s and end up to {worst_end:.0f} s away "
            f"from the runs the data shows; as little as {100 * inside:.0f} % of a range lies inside its run, and a "
            f"range covers as little as {100 * covered:.0f} % of its run"
        )
    text = "".join(parts) + "."
    if synthetic:
        text += (" This replica was not logged by the thesis's testbed, so the mismatch shows how row numbers fail to "
                 "carry from one file to another (a slightly different polling rate moves every later row), not where "
                 "the thesis's runs really were. Timestamps and the data's own energy do not have this problem.")
    return text


def published_comparison(stats: pd.DataFrame, kind: str) -> pd.DataFrame:
    """The thesis's Table 3 (sine) or 4 (random) beside this run's gyro mean and std, deg/s.

    Tests are matched by label to the published column names
    (``[table3].levels``), else by position (runs in time order, quiescent
    last). Devices the thesis did not tabulate are left out.

    Returns
    -------
    pandas.DataFrame
        Index (device, axis, test); columns thesis/this-run mean and std, their
        differences, and the std ratio. Empty when ``kind`` has no table.
    """
    if kind not in THESIS_TABLE:
        return pd.DataFrame()
    key = THESIS_TABLE[kind]
    table = published()[key]
    published_levels = list(table["levels"])
    gyro = stats[stats["sensor"] == "gyro"]
    tests = list(dict.fromkeys(gyro["test"]))
    rows = []
    for device in dict.fromkeys(gyro["device"]):
        if device not in table:
            continue
        std, mean = vibration_table(key, device, "std"), vibration_table(key, device, "mean")
        for position, test in enumerate(tests):
            column = published_levels.index(test) if test in published_levels else (
                len(published_levels) - 1 if test == QUIESCENT_LABEL else position)
            if column >= len(published_levels):
                continue
            for i, axis in enumerate(AXES):
                mine = gyro[(gyro["device"] == device) & (gyro["test"] == test) & (gyro["axis"] == axis)]
                if mine.empty:
                    continue
                m, s = float(mine["mean"].iloc[0]), float(mine["std"].iloc[0])
                rows.append({"device": device, "axis": axis, "test": test,
                             "thesis column": published_levels[column],
                             "thesis mean": mean[i, column], "this run mean": m, "Δ mean": m - mean[i, column],
                             "thesis std": std[i, column], "this run std": s, "Δ std": s - std[i, column],
                             "std ratio": s / std[i, column]})
    return pd.DataFrame(rows).set_index(["device", "axis", "test"]) if rows else pd.DataFrame()


def comparison_sentence(comparison: pd.DataFrame, synthetic: bool, kind: str) -> str:
    """How close this run's Table 3/4 is to the published one."""
    if comparison.empty:
        return "_No published values to compare with for these devices._"
    table = "Table 3" if kind == "sine" else "Table 4"
    text = (f"Across {len(comparison)} device/axis/test cells, the means differ from the thesis's {table} by at most "
            f"{comparison['Δ mean'].abs().max():.2g} deg/s and the stds by at most "
            f"{comparison['Δ std'].abs().max():.2g} deg/s (std ratios "
            f"{comparison['std ratio'].min():.3f}–{comparison['std ratio'].max():.3f}).")
    if synthetic:
        text += (f" The replica is SYNTHETIC and was calibrated to {table} over the generator's own run boundaries, so "
                 "this agreement checks the pipeline (reading, rad/s to deg/s, segmentation, stitching and "
                 "statistics), not the IMUs; the small differences come from the detected edges and the guard bands "
                 "the quiescent stitch drops.")
    return text


def published_headers(kind: str) -> pd.DataFrame:
    """The column headers the thesis printed over its Table 3/4, against what the columns hold.

    For Table 4 the TOML records the mislabelled headers (``published_std_headers``,
    ``published_mean_headers``); where none are recorded, the printed headers
    are taken to be right.
    """
    if kind not in THESIS_TABLE:
        return pd.DataFrame()
    table = published()[THESIS_TABLE[kind]]
    levels = list(table["levels"])
    std_headers = list(table.get("published_std_headers", levels))
    mean_headers = list(table.get("published_mean_headers", levels))
    return pd.DataFrame({"std table headed": std_headers, "mean table headed": mean_headers,
                         "the column holds": levels}, index=pd.Index(range(1, len(levels) + 1), name="column"))


def repeated_quiescent_columns() -> dict[str, bool]:
    """Per device: whether the thesis's Table 4 quiescent column is identical to Table 3's (std and mean)."""
    out = {}
    for device in DEVICES:
        same = all(np.array_equal(vibration_table("table3", device, q)[:, 3], vibration_table("table4", device,
                                                                                              q)[:, 3])
                   for q in ("std", "mean"))
        out[device] = bool(same)
    return out


def repeated_quiescent_sentence() -> str:
    """Whether the thesis's Table 4 quiescent column repeats Table 3's, per device, from the published values."""
    same = repeated_quiescent_columns()
    repeated = [device for device, flag in same.items() if flag]
    if not repeated:
        return "The published quiescent columns of Tables 3 and 4 differ."
    return (f"In the published tables, the quiescent std and mean columns of Table 4 are identical to Table 3's for "
            f"{join_words(repeated)} (all {3 * 2 * len(repeated)} values): the random test's own quiet data does not "
            "appear in the thesis. This chapter's quiescent values come from the random file's own quiet stretches.")


def angle_comparison_curves(tests: Mapping[str, VibrationTest], axis: str) -> tuple[dict, list[str]]:
    """Real-step and constant-dt angles of one axis per test, and the names of the constant-dt curves (to dash)."""
    real = angle_curves(tests, axes=[axis])
    const = angle_curves(tests, axes=[axis], constant_dt_s=THESIS_DT_S)
    merged = {label: {**real[label], **const[label]} for label in real}
    dashed = sorted({name for curves in const.values() for name in curves})
    return merged, dashed


def constant_dt_error_table(tests: Mapping[str, VibrationTest]) -> pd.DataFrame:
    """How far the thesis's constant-0.05 s integration is from the real-time-step one, per test, device, axis.

    Both remove the test's own mean. Columns: the final angle on the real steps
    (deg; the constant-dt sum ends at zero by construction, so it is not
    listed); the largest |constant-dt − real| over the test, sample by sample
    (deg); the largest |real angle| (deg); the duration the constant step
    assumes, ``(n − 1)·0.05 s``, the real duration (s), and the relative error
    of the assumed one (%).
    """
    rows = []
    for label, test in tests.items():
        for device in dict.fromkeys(c[0] for c in test.channels.columns if c[1] == "gyro"):
            for axis in axes_in(test.channels, device, "gyro"):
                rate = test.channels[(device, "gyro", axis)].to_numpy(float)
                real = cumulative_angle(rate, test.time_s)
                const = cumulative_angle_constant_dt(rate, THESIS_DT_S)
                assumed = (rate.size - 1) * THESIS_DT_S
                rows.append({"test": label, "device": device, "axis": axis,
                             "final angle, real steps (deg)": float(real[-1]),
                             "max |constant-dt − real| (deg)": float(np.max(np.abs(const - real))),
                             "max |real angle| (deg)": float(np.max(np.abs(real))),
                             "assumed duration (s)": assumed, "real duration (s)": test.duration_s,
                             "duration error (%)": 100.0 * (assumed / test.duration_s - 1.0)
                             if test.duration_s > 0 else np.nan})
    return pd.DataFrame(rows).set_index(["test", "device", "axis"])


def constant_dt_sentence(errors: pd.DataFrame, axis: str) -> str:
    """The size of the thesis's constant-dt error on the vibrated axis, from :func:`constant_dt_error_table`."""
    mine = errors.xs(axis, level="axis")
    duration = mine["duration error (%)"] / 100.0
    return (
        f"With a constant {THESIS_DT_S:g} s step the thesis's time axis misstates the real duration of a test by "
        f"{span_text(100 * duration.min(), 100 * duration.max(), '+.2g', ' %')}, and the constant-dt angle strays from "
        f"the real-step one by up to {mine['max |constant-dt − real| (deg)'].max():.3g}° on the {axis} axis, against "
        f"real excursions of up to {mine['max |real angle| (deg)'].max():.3g}°. Its end value is zero by construction; "
        f"on the real steps it ends at {mine['final angle, real steps (deg)'].abs().max():.2g}° at most, because "
        "jittered steps weight the samples unequally."
    )


def vibration_errata(kind: str) -> list:
    """What to show under the thesis's Table 3/4 comparison: for Table 4, its mislabelled headers, repeated column."""
    from IPython.display import Markdown

    if kind != "random":
        return []
    return [Markdown(note("04_random_vibration", "errata")), published_headers(kind),
            Markdown(repeated_quiescent_sentence())]
