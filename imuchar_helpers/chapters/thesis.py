"""The thesis's part of the chapters: its published tables beside a run's results, and its thesis-only text.

These are the numbers printed in Young (2015), typed in once in
``imuchar_helpers/data/thesis_published.toml``. They are never inputs to an
analysis; the SYNTHETIC replica generator is calibrated to them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.vibration import cumulative_angle, cumulative_angle_constant_dt
from imuchar_helpers.chapters.context import axes_in
from imuchar_helpers.chapters.vibration import QUIESCENT_LABEL, RecordSegmentation, VibrationTest, angle_curves
from imuchar_helpers.chapters.vibration_views import join_words as _join, span_text as _span
from imuchar_helpers.io.published import published
from imuchar_helpers.units import AXES

#: The thesis's assumed constant step for its integrated cumulative sum, s.
THESIS_DT_S = 0.05
#: Which published table and which testbed row ranges belong to which kind of run.
THESIS_TABLE = {"sine": "table3", "random": "table4"}
THESIS_ROWS = {"sine": "sine_rows", "random": "random_rows"}


def table1_comparison(measured: pd.DataFrame) -> pd.DataFrame:
    """Thesis Table 1 beside a run's bias and std.

    Parameters
    ----------
    measured : pandas.DataFrame
        :func:`imuchar_helpers.analysis.statistics.bias_std_table` output, index (device, sensor, axis).

    Returns
    -------
    pandas.DataFrame
        One row per device/sensor/axis present in both, with the published and
        measured mean and std and their differences (same units as the table).
    """
    table1 = published()["table1"]
    rows = []
    for (device, sensor, axis), row in measured.iterrows():
        if device not in table1 or sensor not in table1[device]:
            continue
        i = AXES.index(axis)
        pub = table1[device][sensor]
        rows.append(
            {
                "device": device, "sensor": sensor, "axis": axis, "unit": row["unit"],
                "thesis mean": pub["mean"][i], "this run mean": row["bias"],
                "Δ mean": row["bias"] - pub["mean"][i],
                "thesis std": pub["std"][i], "this run std": row["std"],
                "std ratio": row["std"] / pub["std"][i],
            }
        )
    return pd.DataFrame(rows).set_index(["device", "sensor", "axis"]) if rows else pd.DataFrame()


# --------------------------------------------------------------------------- vibration chapters: Tables 3 and 4, row ranges, constant step


def thesis_row_ranges(time_s, kind: str, segmentation: RecordSegmentation | None = None) -> pd.DataFrame:
    """Where the thesis's hard-coded row ranges fall on this file's time axis.

    The thesis code cut the runs as 1-based, inclusive row ranges (recorded under
    ``[testbed]`` in ``thesis_published.toml``). This maps each range to the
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
    from imuchar_helpers.io.published import published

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
        return f"The thesis's row ranges reach beyond the end of this file ({np.asarray(time_s).size} rows); they cannot apply to it."
    step_ms = 1e3 * float(np.mean(np.diff(np.asarray(time_s, float))))
    durations = rows["duration (s)"].dropna()
    parts = [
        f"Each of the thesis's {kind} row ranges holds {int(rows['rows'].iloc[0]):,} rows; at this file's mean step of "
        f"{step_ms:.1f} ms that is {_span(durations.min(), durations.max(), '.0f', ' s')}"
    ]
    if "Δ start (s)" in rows:
        worst_start = float(np.nanmax(np.abs(rows["Δ start (s)"])))
        worst_end = float(np.nanmax(np.abs(rows["Δ end (s)"])))
        inside = float(np.nanmin(rows["fraction of range inside the run"]))
        covered = float(np.nanmin(rows["fraction of the run covered"]))
        parts.append(
            f". Laid on this file, the ranges start up to {worst_start:.0f} s and end up to {worst_end:.0f} s away from "
            f"the runs the data shows; as little as {100 * inside:.0f} % of a range lies inside its run, and a range covers "
            f"as little as {100 * covered:.0f} % of its run"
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
    from imuchar_helpers.io.published import published, vibration_table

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
            f"{comparison['Δ mean'].abs().max():.2g} deg/s and the stds by at most {comparison['Δ std'].abs().max():.2g} deg/s "
            f"(std ratios {comparison['std ratio'].min():.3f}–{comparison['std ratio'].max():.3f}).")
    if synthetic:
        text += (f" The replica is SYNTHETIC and was calibrated to {table} over the generator's own run boundaries, so this "
                 "agreement checks the pipeline (reading, rad/s to deg/s, segmentation, stitching and statistics), not "
                 "the IMUs; the small differences come from the detected edges and the guard bands the quiescent stitch drops.")
    return text


def published_headers(kind: str) -> pd.DataFrame:
    """The column headers the thesis printed over its Table 3/4, against what the columns hold.

    For Table 4 the TOML records the mislabelled headers (``published_std_headers``,
    ``published_mean_headers``); where none are recorded, the printed headers
    are taken to be right.
    """
    from imuchar_helpers.io.published import published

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
    from imuchar_helpers.io.published import vibration_table

    out = {}
    for device in ("epson", "sbg"):
        same = all(np.array_equal(vibration_table("table3", device, q)[:, 3], vibration_table("table4", device, q)[:, 3])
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
            f"{_join(repeated)} (all {3 * 2 * len(repeated)} values): the random test's own quiet data does not appear "
            "in the thesis. This chapter's quiescent values come from the random file's own quiet stretches.")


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
        f"{_span(100 * duration.min(), 100 * duration.max(), '+.2g', ' %')}, and the constant-dt angle strays from the real-step one by up to "
        f"{mine['max |constant-dt − real| (deg)'].max():.3g}° on the {axis} axis, against real excursions of up to "
        f"{mine['max |real angle| (deg)'].max():.3g}°. Its end value is zero by construction; on the real steps it ends at "
        f"{mine['final angle, real steps (deg)'].abs().max():.2g}° at most, because jittered steps weight the samples unequally."
    )


def vibration_errata(kind: str) -> list:
    """What to show under the thesis's Table 3/4 comparison: for Table 4, its mislabelled headers and repeated column."""
    from IPython.display import Markdown

    if kind != "random":
        return []
    return [Markdown(note("04_random_vibration", "errata")), published_headers(kind), Markdown(repeated_quiescent_sentence())]



# --------------------------------------------------------------------------- the chapters' thesis-only text

_VIBRATION_COMMON = {
    "timing": "The thesis testbed polled three IMUs in one loop; its steps were not a clean 50 ms.",
    "truth": "For the SYNTHETIC replica of the thesis's runs the generator's true run boundaries are known, which tests the segmentation itself:",
    "constant_dt": (
        "### The thesis's constant step\n\n"
        "The thesis removed each test's mean from the rate, multiplied by a constant 0.05 s and summed. The figure puts "
        "that constant-0.05 s version (dashed, on its own assumed time axis) beside the real-step one for the shaken axis; "
        "the table gives, per test and device, the largest gap between the two, the error in the duration the constant "
        "step assumes, and the final value on the real steps (the other axes are in the chapter's `constant_dt_error` "
        "table). Removing each test's own mean forces the constant-dt sum to end at zero whatever the data, which is why "
        "the table above also integrates with the **quiescent** mean removed."
    ),
}

#: Thesis-only text of each chapter, by key (Markdown); shown by ``ChapterContext.thesis_part``.
NOTES: dict[str, dict[str, str]] = {
    "01_static_bias": {
        "overview": ("This run is the thesis's (Young 2015). The thesis (section 4.1, Table 1) reports the bias and "
                     "standard deviation of a 5 h record of the Epson and the SBG Ellipse; its figures 22–25 are this "
                     "chapter's raw and debiased plots."),
        "timing": "The thesis testbed polled three IMUs in one loop, so its steps were not a clean 50 ms.",
        "table1": (
            "## Compared with the thesis\n\n"
            "The published Table 1 stands beside this run's values. The replica is SYNTHETIC and was calibrated to "
            "Table 1, so agreement here checks the pipeline (reading, unit conversion from rad/s and g, statistics), "
            "not the IMUs."
        ),
    },
    "03_sine_sweep": {
        **_VIBRATION_COMMON,
        "overview": (
            "This run is the thesis's (Young 2015, chapter 6): the Epson and SBG Ellipse IMUs on a vibration table for "
            "three constant-amplitude sine sweeps from 2 Hz to 2 kHz, 408 s each, at 1/8, 1/4 and 1/2 g_rms along the "
            "IMU x axis. The thesis cut the runs with row ranges typed into its MATLAB code, integrated on an assumed "
            "constant 0.05 s step and drew its spectra from unscaled `fft` magnitudes; the sections below compare "
            "those choices with the data. This chapter's figures correspond to the thesis's Fig. 39–45 and its "
            "Appendix C1–C2 and C5–C6; its mean-and-std table to Table 3."
        ),
        "row_ranges": (
            "### The thesis's row ranges on this file\n\n"
            "The sine row ranges the thesis hard-coded (recorded under `[testbed]` in "
            "`imuchar_helpers/data/thesis_published.toml`) laid on this file's time axis and compared with the runs the "
            "data shows."
        ),
        "spectra": (
            "The thesis drew its IMU spectra (Figs. 43–45) from raw `fft` magnitudes, which have no unit and change with "
            "the record length. Its sweep ran from 2 Hz to 2 kHz: all but its lowest octaves lie above the ~10 Hz Nyquist "
            "frequency of the ~20 Hz logs. The spectra in its Fig. 37 and Appendix B (sine sweep) are the **vibration "
            "table's own control spectra**, measured by the table's accelerometer at its rate; they are not IMU data, "
            "and nothing in the IMU logs can reproduce them."
        ),
        "comparison": (
            "## Compared with the thesis\n\n"
            "The published Table 3 stands beside this run's gyro means and stds. The replica is **SYNTHETIC**: it was "
            "calibrated to Table 3, run by run and for the quiescent stitch, so agreement here checks the pipeline "
            "(reading, rad/s to deg/s, segmentation, stitching, statistics), not the IMUs."
        ),
        "conclusions": (
            "The thesis's conclusions from this test rest on its std table alone: that the SBG is about four times "
            "noisier than the Epson, and that vibration changes little. This run's ratio between the devices is in the "
            "mean-and-std section; whether vibration changes the bias or the noise is answered, with an uncertainty, in "
            "the sensitivity section. The thesis's spectra (Figs. 43–45) cannot be compared: they were unscaled `fft` "
            "magnitudes of ~20 Hz data, and its shaker spectra (Fig. 37 and Appendix B (sine sweep)) are not IMU data."
        ),
    },
    "04_random_vibration": {
        **_VIBRATION_COMMON,
        "overview": (
            "This run is the thesis's (Young 2015, chapter 7): the Epson and SBG Ellipse IMUs on a vibration table for "
            "three broadband random runs of 300 s each, at 0.67, 0.48 and 0.21 g_rms along the IMU x axis. The thesis "
            "cut the runs with row ranges typed into its MATLAB code, integrated on an assumed constant 0.05 s step and "
            "drew its spectra from unscaled `fft` magnitudes; the sections below compare those choices with the data. "
            "This chapter's figures correspond to the thesis's Fig. 46–51 and its Appendix C3–C4 and C7–C8; its "
            "mean-and-std table to Table 4. The thesis does not state the random test's band; the chapter's "
            "parameters assume 20 Hz–2 kHz, the usual range of random vibration specifications."
        ),
        "row_ranges": (
            "### The thesis's row ranges on this file\n\n"
            "The random row ranges the thesis hard-coded (recorded under `[testbed]` in "
            "`imuchar_helpers/data/thesis_published.toml`) laid on this file's time axis and compared with the runs the "
            "data shows."
        ),
        "spectra": (
            "The thesis drew its IMU spectra (Figs. 49–51) from raw `fft` magnitudes, which have no unit and change with "
            "the record length. Whatever its random band was, it lies almost entirely above the ~10 Hz Nyquist frequency "
            "of the ~20 Hz logs. The spectra in its Fig. 38 and Appendix B (random test) are the **vibration table's own "
            "control spectra**, measured by the table's accelerometer at its rate; they are not IMU data, and nothing in "
            "the IMU logs can reproduce them."
        ),
        "comparison": (
            "## Compared with the thesis\n\n"
            "The published Table 4 stands beside this run's gyro means and stds. The replica is **SYNTHETIC**: it was "
            "calibrated to Table 4, run by run and for the quiescent stitch, so agreement here checks the pipeline "
            "(reading, rad/s to deg/s, segmentation, stitching, statistics), not the IMUs."
        ),
        "errata": (
            "**Table 4's headers are wrong in the thesis.** Its std table is headed \"1/8G 1/4G 1/2G\", the sine sweep's "
            "levels, and its mean table \".067G .48G .215G\"; the columns are the 0.67, 0.48 and 0.21 g_rms random runs. "
            "Its quiescent column also repeats Table 3's exactly, although the random file has its own quiet stretches; "
            "the check below compares the two published columns. The comparison above reads the published columns in "
            "their printed order, as the runs they hold."
        ),
        "conclusions": (
            "The thesis's conclusions from this test rest on its std table alone: that the SBG is about four times "
            "noisier than the Epson, and that vibration changes little. This run's ratio between the devices is in the "
            "mean-and-std section; whether vibration changes the bias or the noise is answered, with an uncertainty, in "
            "the sensitivity section. The thesis's spectra (Figs. 49–51) cannot be compared: they were unscaled `fft` "
            "magnitudes of ~20 Hz data, and its shaker spectra (Fig. 38 and Appendix B (random test)) are not IMU data."
        ),
    },
    "05_gyro_model": {
        "overview": (
            "This run is the thesis's (Young 2015). The thesis (section 4.4) built a gyro model in Simulink: white rate "
            "noise into a sensitivity gain, a dynamics block and a saturation. It ran it still for 5 h with an angle "
            "random walk of 0.2 deg/√h and a gain of 0.125, reported a mean of −0.045 deg/s and showed the Allan plot "
            "of the result (Fig. 30 and 31). The first section below redoes that run and tests its mean; the rest of "
            "the chapter is the same for every run."
        ),
        "simulink": (
            "## The thesis's Simulink run, redone (Fig. 30 and 31)\n\n"
            "The thesis gives the ARW (0.2 deg/√h, the Epson datasheet value), the gain (0.125), a zero bias, a dynamics "
            "block and a 16-bit saturation, and a 5 h stationary run. It does not give the transfer function, where the "
            "gain acts, the range behind \"16 bits\" or the sampling rate. The assumptions made to fill those gaps are "
            "listed under the figure; with the table still, none of them changes the noise. The run below is the model "
            "as described, at 20 Hz (the rate of the thesis's recordings)."
        ),
        "mean": (
            "### Why the thesis's mean cannot come from its model\n\n"
            "A model with zero bias and white noise only has a record mean that is itself a zero-mean random number, "
            "with a standard error of N/√T for a density N and a length T. The table tests that, and a list of other "
            "mechanisms that could shift a mean, each at the level the thesis states or implies: the standard error "
            "(random mechanisms) or the offset (fixed ones), how far the reported mean lies from zero in those units, "
            "and the level each mechanism would need to produce it. The first row follows from the model as the thesis "
            "describes it and is not in doubt. Every row marked *inference* is a guess at what the unpublished diagram "
            "might have contained: the arithmetic says which guesses are *able* to give −0.045 deg/s, not which one did."
        ),
        "table2": (
            "## Compared with the thesis and the datasheets\n\n"
            "The thesis's Table 2 (its Allan values per axis and the datasheet values) beside the terms this run's "
            "measured model uses. The replica is SYNTHETIC: its noise was built from the datasheet terms and scaled to "
            "the thesis's Table 1 standard deviations, so agreement with the datasheet checks the pipeline, not the "
            "IMUs. The thesis's own Allan values are discussed in the Allan chapter."
        ),
    },
}


def note(chapter: str, key: str) -> str:
    """The thesis-only text ``key`` of ``chapter`` ("" when the chapter has none by that key)."""
    return NOTES.get(chapter, {}).get(key, "")
