"""The vibration chapters' tables and sentences: views of what :mod:`imuchar_helpers.chapters.vibration` computes.

Nothing here computes a statistic: every function reshapes a result of
:func:`~imuchar_helpers.chapters.vibration.analyse_vibration` (its segmentation,
tests, statistics table and sensitivity fits) into a table for display or a
sentence whose every number comes from the data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.segmentation import EXCITATION
from imuchar_helpers.analysis.spectra import nyquist_hz
from imuchar_helpers.analysis.vibration import SensitivityResult
from imuchar_helpers.chapters.vibration import (
    QUIESCENT_LABEL,
    RecordSegmentation,
    VibrationTest,
    gyro_axis,
    sensor_axes,
)
from imuchar_helpers.units import AXES


def segments_table(segmentation: RecordSegmentation, time_s) -> pd.DataFrame:
    """Every run and quiescent piece: label, kind, start and end (file clock and from the record start), duration, s."""
    t0 = float(np.asarray(time_s, float)[0])
    rows = []
    for segment in segmentation.result.segments:
        rows.append({
            "label": segment.label, "kind": segment.kind,
            "level (g_rms)": segmentation.levels_grms.get(segment.label, np.nan),
            "start (s)": segment.start_s, "end (s)": segment.end_s,
            "start from record start (s)": segment.start_s - t0, "end from record start (s)": segment.end_s - t0,
            "duration (s)": segment.duration_s,
        })
    return pd.DataFrame(rows).set_index("label")


def device_agreement_table(segmentation: RecordSegmentation) -> pd.DataFrame:
    """Run edges found by each device's accelerometer, and their offset from the edges used, s.

    Rows are (run label, device); a device whose search failed or found other
    runs gets NaN and a note.
    """
    rows = []
    for name, other in segmentation.by_device.items():
        for i, used in enumerate(segmentation.excitation):
            row = {"run": used.label, "device": name, "used for segments": name == segmentation.device}
            if isinstance(other, str) or len(other.excitation) != len(segmentation.excitation):
                note = other if isinstance(other, str) else f"found {len(other.excitation)} runs"
                row.update({"start (s)": np.nan, "end (s)": np.nan, "Δ start (s)": np.nan, "Δ end (s)": np.nan,
                            "note": note})
            else:
                found = other.excitation[i]
                row.update({"start (s)": found.start_s, "end (s)": found.end_s,
                            "Δ start (s)": found.start_s - used.start_s, "Δ end (s)": found.end_s - used.end_s,
                            "note": ""})
            rows.append(row)
    return pd.DataFrame(rows).set_index(["run", "device"])


def truth_table(segmentation: RecordSegmentation, plan) -> pd.DataFrame:
    """Detected run edges against known true ones (e.g. a SYNTHETIC generator's plan), s.

    ``plan`` is a sequence of objects with ``label``, ``start_s`` and ``end_s``
    (the truth's end is exclusive: the last sample inside lies up to one step before it).
    """
    truth = {p.label: p for p in plan}
    rows = []
    for segment in segmentation.excitation:
        true = truth.get(segment.label)
        if true is None:
            continue
        rows.append({"run": segment.label, "true start (s)": true.start_s, "detected start (s)": segment.start_s,
                     "Δ start (s)": segment.start_s - true.start_s, "true end (s)": true.end_s,
                     "detected end (s)": segment.end_s, "Δ end (s)": segment.end_s - true.end_s})
    return pd.DataFrame(rows).set_index("run") if rows else pd.DataFrame()


def tests_table(tests: Mapping[str, VibrationTest]) -> pd.DataFrame:
    """Per test: kind, level, pieces joined, samples, duration (s)."""
    rows = [{"test": k, "kind": v.kind, "level (g_rms)": v.level_grms, "pieces": v.pieces, "samples": len(v.time_s),
             "duration (s)": v.duration_s} for k, v in tests.items()]
    return pd.DataFrame(rows).set_index("test")


def mean_std_table(stats: pd.DataFrame, *, sensor: str = "gyro") -> pd.DataFrame:
    """The published mean-and-std layout: rows (device, axis), columns (std | mean, test), in the sensor's unit."""
    part = stats[stats["sensor"] == sensor]
    order = list(dict.fromkeys(part["test"]))
    wide = part.pivot_table(index=["device", "axis"], columns="test", values=["std", "mean"], sort=False)
    wide = wide.reindex(columns=pd.MultiIndex.from_product([["std", "mean"], order]))
    devices = list(dict.fromkeys(part["device"]))
    return wide.reindex(pd.MultiIndex.from_product([devices, list(AXES)], names=["device", "axis"])).dropna(how="all")


def grms_table(stats: pd.DataFrame) -> pd.DataFrame:
    """Accelerometer g_rms (g) per device and axis (rows) and test (columns), from the Welch PSDs."""
    part = stats[stats["sensor"] == "accel"]
    if part.empty:
        return pd.DataFrame()
    order = list(dict.fromkeys(part["test"]))
    wide = part.pivot_table(index=["device", "axis"], columns="test", values="g_rms", sort=False)
    return wide[order]


def excitation_seen_table(stats: pd.DataFrame, axis: str) -> pd.DataFrame:
    """What each accelerometer saw of each run on the vibrated axis, g_rms.

    Columns: commanded level; measured g_rms (0 to Nyquist); the quiescent
    g_rms; the excess √(g_run² − g_quiet²) (the part the vibration added, NaN
    when the run is not above the quiet level); and excess/commanded.
    """
    part = stats[(stats["sensor"] == "accel") & (stats["axis"] == axis)]
    rows = []
    for device in dict.fromkeys(part["device"]):
        mine = part[part["device"] == device].set_index("test")
        quiet = float(mine.loc[QUIESCENT_LABEL, "g_rms"])
        for label, row in mine.iterrows():
            if row["kind"] != EXCITATION:
                continue
            excess = math.sqrt(row["g_rms"] ** 2 - quiet**2) if row["g_rms"] > quiet else np.nan
            level = row["level_grms"]
            rows.append({"device": device, "test": label, "commanded (g_rms)": level, "measured (g_rms)": row["g_rms"],
                         "quiescent (g_rms)": quiet, "excess over quiescent (g_rms)": excess,
                         "excess / commanded": excess / level if level and np.isfinite(level) else np.nan})
    return pd.DataFrame(rows).set_index(["device", "test"]) if rows else pd.DataFrame()


def running_std_summary(running_by_axis: Mapping[str, Mapping]) -> pd.DataFrame:
    """Median and 95th percentile of the running std, per (device, axis) and test, in the data's unit.

    ``running_by_axis`` maps axis -> the output of :func:`running_std_by_test`.
    """
    rows = []
    for axis, by_test in running_by_axis.items():
        for label, curves in by_test.items():
            for device, result in curves.items():
                rows.append({"device": device, "axis": axis, "test": label, "median": float(np.median(result.std)),
                             "95th percentile": float(np.percentile(result.std, 95)), "windows": int(result.std.size)})
    frame = pd.DataFrame(rows)
    order = list(dict.fromkeys(frame["test"]))
    wide = frame.pivot_table(index=["device", "axis"], columns="test", values=["median", "95th percentile"], sort=False)
    return wide.reindex(columns=pd.MultiIndex.from_product([["median", "95th percentile"], order]))


def final_angle_table(stats: pd.DataFrame) -> pd.DataFrame:
    """Final integrated angles per (device, axis) and test, deg: own mean removed, and quiescent mean removed."""
    part = stats[stats["sensor"] == "gyro"]
    order = list(dict.fromkeys(part["test"]))
    wide = part.pivot_table(index=["device", "axis"], columns="test",
                            values=["final_angle_deg", "final_angle_rest_bias_deg"], sort=False)
    wide = wide.reindex(columns=pd.MultiIndex.from_product([["final_angle_deg", "final_angle_rest_bias_deg"], order]))
    return wide.rename(columns={"final_angle_deg": "own mean removed (deg)",
                                "final_angle_rest_bias_deg": "quiescent mean removed (deg)"}, level=0)


def sensitivity_table(sens: Mapping[str, Mapping[str, SensitivityResult]]) -> pd.DataFrame:
    """Bias and noise slopes per device and axis with standard errors, 95 % intervals and verdicts.

    Slopes in deg/s per g_rms (and the bias slope in deg/h per g_rms, ×3600).
    """
    rows = []
    for device, by_axis in sens.items():
        for axis, result in by_axis.items():
            rows.append({
                "device": device, "axis": axis,
                "bias slope (deg/s per g_rms)": result.bias.slope, "bias slope se": result.bias.slope_se,
                "bias 95 % low": result.bias.slope_ci95[0], "bias 95 % high": result.bias.slope_ci95[1],
                "bias slope (deg/h per g_rms)": 3600.0 * result.bias.slope,
                "bias verdict": result.bias.verdict, "bias Birge ratio": result.bias.scale,
                "std slope (deg/s per g_rms)": result.noise.slope, "std slope se": result.noise.slope_se,
                "std verdict": result.noise.verdict, "points": len(result.levels_grms),
            })
    return pd.DataFrame(rows).set_index(["device", "axis"]) if rows else pd.DataFrame()


def span_text(low: float, high: float, fmt: str = ".3g", unit: str = "") -> str:
    """``"a–b unit"``, or one value where both print the same."""
    a, b = format(low, fmt), format(high, fmt)
    if a == b:
        return f"{a}{unit}"
    # a dash between signed numbers reads as a minus sign
    return f"{a} to {b}{unit}" if ("+" in fmt or low < 0 or high < 0) else f"{a}–{b}{unit}"


def join_words(items: Sequence[str]) -> str:
    """``"a, b and c"``: the items as a sentence lists them."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def segmentation_sentence(segmentation: RecordSegmentation, time_s) -> str:
    """What was found, from which device, with which threshold."""
    r = segmentation.result
    t0 = float(np.asarray(time_s, float)[0])
    runs = [f"**{s.label}** from {s.start_s - t0:.1f} s to {s.end_s - t0:.1f} s ({s.duration_s:.1f} s)"
            for s in r.excitation]
    quiet_total = sum(s.duration_s for s in r.quiescent)
    text = (
        f"The {segmentation.device} accelerometer on the {segmentation.axis} axis defines the segments: its running "
        f"RMS ({r.window_s:g} s window) rests at {1e3 * r.quiet_level:.3g} mg between runs, and the threshold is "
        f"{1e3 * r.threshold:.3g} mg. It finds {len(r.excitation)} run(s): {join_words(runs) if runs else 'none'} "
        f"(times from the start of the record). {len(r.quiescent)} quiet stretch(es) totalling {quiet_total:.0f} s "
        f"remain once {r.guard_s:g} s is dropped on each side of every run"
    )
    text += f", and {len(r.bursts)} short burst(s) were set aside as not runs." if r.bursts else "."
    if r.overridden:
        text += f" The boundaries of {join_words(list(r.overridden))} come from the manifest's `segments` overrides."
    others = [(name, res) for name, res in segmentation.by_device.items() if name != segmentation.device]
    for name, other in others:
        if isinstance(other, str):
            text += f" The {name} accelerometer could not be segmented the same way ({other})."
        elif len(other.excitation) != len(r.excitation):
            text += f" The {name} accelerometer finds {len(other.excitation)} runs instead; check the record."
        else:
            worst = max(max(abs(a.start_s - b.start_s), abs(a.end_s - b.end_s)) for a, b in zip(other.excitation,
                                                                                                r.excitation))
            text += (f" The {name} accelerometer, searched the same way, puts every run edge within {worst:.2f} s "
                     "of these.")
    return text


def truth_sentence(truth: pd.DataFrame) -> str:
    """How close the detected edges are to the generator's true ones."""
    if truth.empty:
        return "_No known true boundaries to compare with._"
    worst = float(np.max(np.abs(truth[["Δ start (s)", "Δ end (s)"]].to_numpy())))
    return (f"Against the boundaries the replica generator used, the detected edges are off by at most {worst:.2f} s "
            f"(the true end is exclusive, so a detected end lies up to one sample step before it).")


def nyquist_sentence(fs: float, band_hz: tuple[float, float]) -> str:
    """The Nyquist limit against the excitation band, plainly."""
    nyq = nyquist_hz(fs)
    low, high = band_hz
    fraction = max(0.0, min(nyq, high) - low) / (high - low)
    share = ("none of that band lies below Nyquist" if fraction == 0.0 else
             f"only {100 * fraction:.2g} % of that band (by width) lies below Nyquist, at its very bottom")
    return (
        f"The IMUs were read at {fs:.2f} Hz, so these spectra end at the Nyquist frequency of {nyq:.2f} Hz. The shaker "
        f"drove {low:g}–{high:g} Hz: {share}. Everything above it is either removed by the IMU's internal low-pass "
        f"filter before the sample is read or folded (aliased) into 0–{nyq:.2g} Hz, where it cannot be told from a "
        "real low-frequency signal. These spectra therefore cannot show the excitation's spectrum, its resonances or "
        "its upper band."
    )


def grms_sentence(seen: pd.DataFrame, synthetic: bool = False) -> str:
    """The measured excitation against the commanded one, on the vibrated axis."""
    if seen.empty:
        return "_No accelerometer: no g_rms._"
    parts = []
    for device in dict.fromkeys(seen.index.get_level_values("device")):
        mine = seen.loc[device]
        quiet = float(mine["quiescent (g_rms)"].iloc[0])
        runs = ", ".join(f"{row['measured (g_rms)'] * 1e3:.3g} mg_rms in {label}" for label, row in mine.iterrows())
        ratio = mine["excess / commanded"].dropna()
        text = f"The {device} accelerometer reads {runs}, against {quiet * 1e3:.3g} mg_rms at rest"
        if not ratio.empty:
            text += (f"; the part the vibration added, √(g_run² − g_rest²), is "
                     f"{span_text(100 * ratio.min(), 100 * ratio.max(), '.2g', ' %')} of the commanded level")
        parts.append(text + ".")
    if synthetic:
        parts.append("On this SYNTHETIC replica that fraction is the generator's assumed coupling through the IMUs' "
                     "filters, so it says nothing about the real IMUs; on a real recording a small fraction is "
                     "expected, because the internal low-pass filter removes most of a band that lies above Nyquist.")
    return " ".join(parts)


def sensitivity_sentence(sens: Mapping[str, Mapping[str, SensitivityResult]], axis: str) -> str:
    """Per device: the bias and noise sensitivity on the vibrated axis,
    and whether any axis is distinguishable from zero.
    """
    if not sens:
        return ("_The manifest gives no `levels_grms` for this run, so there is no excitation level to regress on; "
                "the vibration sensitivity is not computed._")
    parts = []
    for device, by_axis in sens.items():
        if axis in by_axis:
            r = by_axis[axis]
            parts.append(
                f"For the **{device}** {axis} gyro, the bias changes by {r.bias.slope:+.2g} ± {r.bias.slope_se:.2g} "
                f"deg/s per g_rms ({3600 * r.bias.slope:+.3g} ± {3600 * r.bias.slope_se:.2g} deg/h per g_rms; "
                f"95 % interval {r.bias.slope_ci95[0]:+.2g} to {r.bias.slope_ci95[1]:+.2g}), which is "
                f"**{r.bias.verdict}**; its std changes by {r.noise.slope:+.2g} ± {r.noise.slope_se:.2g} deg/s per "
                f"g_rms, {r.noise.verdict}."
            )
            if r.bias.scale > 2.0:
                parts.append(
                    f"Its run means scatter about the line {r.bias.scale:.1f}× more than their standard errors allow "
                    f"(Birge ratio): the bias differs from run to run by more than the noise explains, but not in "
                    f"proportion to the level (a bias wandering over the minutes between runs would do this), so the "
                    f"interval is widened accordingly."
                )
        hits = [f"{a} (bias)" for a, r in by_axis.items() if r.bias.verdict == "distinguishable from zero"]
        hits += [f"{a} (std)" for a, r in by_axis.items() if r.noise.verdict == "distinguishable from zero"]
        parts.append(f"Over all its axes, {join_words(hits)} {'is' if len(hits) == 1 else 'are'} distinguishable from "
                     "zero."
                     if hits else f"No {device} axis shows a bias or std slope distinguishable from zero.")
    return " ".join(parts)


def angle_sentence(stats: pd.DataFrame, axis: str) -> str:
    """The largest angle a bias calibrated at rest leaves over a run, on the vibrated axis."""
    gyro = stats[(stats["sensor"] == "gyro") & (stats["axis"] == axis) & (stats["kind"] == EXCITATION)]
    if gyro.empty:
        return f"_No gyro on the {axis} axis: no angle drift._"
    worst = gyro.loc[gyro["final_angle_rest_bias_deg"].abs().idxmax()]
    return (f"Removing the bias measured at rest instead of each run's own mean, the largest angle accumulated "
            f"over a run is {worst['final_angle_rest_bias_deg']:+.2f}° ({worst['device']} {axis}, {worst['test']}, "
            f"{worst['duration_s']:.0f} s): that is what a bias calibrated on the table would leave uncorrected.")


def tests_sentence(tests: Mapping[str, VibrationTest]) -> str:
    """One sentence on the tests: how many runs and how long, and the quiescent stitch's length and pieces."""
    quiet = tests[QUIESCENT_LABEL]
    runs = [t for t in tests.values() if t.kind == EXCITATION]
    return (f"{len(runs)} run(s) of "
            f"{span_text(min(t.duration_s for t in runs), max(t.duration_s for t in runs), '.0f', ' s')}, and a "
            f"quiescent stitch of {quiet.duration_s:.0f} s joined from {quiet.pieces} piece(s)." if runs else
            f"No runs; a quiescent stitch of {quiet.duration_s:.0f} s.")


def std_sentence(stats: pd.DataFrame, axis: str) -> str:
    """Per device: the gyro std on the vibrated axis, runs against the quiescent."""
    gyro = stats[(stats["sensor"] == "gyro") & (stats["axis"] == axis)]
    parts = []
    for device in dict.fromkeys(gyro["device"]):
        mine = gyro[gyro["device"] == device].set_index("test")
        quiet = mine.loc[QUIESCENT_LABEL]
        runs = mine[mine["kind"] == EXCITATION]
        if runs.empty:
            continue
        ratio = runs["std"] / quiet["std"]
        parts.append(f"The {device} {axis} gyro std is "
                     f"{span_text(runs['std'].min(), runs['std'].max(), '.4f', ' deg/s')} in the runs against "
                     f"{quiet['std']:.4f} deg/s at rest (ratio {span_text(ratio.min(), ratio.max(), '.2f')}).")
    devices = list(dict.fromkeys(gyro["device"]))
    if len(devices) == 2:
        a, b = (gyro[(gyro["device"] == d) & (gyro["test"] == QUIESCENT_LABEL)]["std"].iloc[0] for d in devices)
        louder, quieter = (devices[0], devices[1]) if a > b else (devices[1], devices[0])
        parts.append(f"At rest the {louder} is {max(a, b) / min(a, b):.1f}× noisier than the {quieter} on this axis.")
    return " ".join(parts)


def summary_sentences(
    segmentation: RecordSegmentation, stats: pd.DataFrame, sens: Mapping, seen: pd.DataFrame,
    *, fs: float, band_hz: tuple[float, float],
) -> str:
    """The chapter's findings as a Markdown list, every number from the results.

    The gyro findings speak of the vibrated axis, or of the first gyro axis
    there is when no gyro carries it (:func:`gyro_axis`); a run without a gyro
    has none.
    """
    axis = segmentation.axis
    runs = segmentation.excitation
    quiet_total = sum(s.duration_s for s in segmentation.quiescent)
    lines = [
        f"- **Segments from the data.** {len(runs)} run(s) ({join_words([s.label for s in runs]) if runs else 'none'}) "
        f"found from the {segmentation.device} {axis} accelerometer, and {quiet_total:.0f} s of quiet data in "
        f"{len(segmentation.quiescent)} piece(s) for the quiescent reference.",
    ]
    gaxis = gyro_axis(stats, axis)
    if gaxis is not None:
        lines += [f"- **Noise under vibration.** {std_sentence(stats, gaxis)}",
                  f"- **Angle drift.** {angle_sentence(stats, gaxis)}"]
    if not seen.empty:
        lines.append(f"- **What the accelerometers saw.** {grms_sentence(seen)}")
    lines.append(f"- **Spectra.** Nothing above the {nyquist_hz(fs):.3g} Hz Nyquist limit is resolved, against a "
                 f"{band_hz[0]:g}–{band_hz[1]:g} Hz excitation; the IMU spectra show only what the internal filters "
                 f"passed or aliased below it.")
    if gaxis is None:
        lines.append("- **Gyro findings** left out: the run has no gyro.")
    elif sens:
        verdicts = []
        for device, by_axis in sens.items():
            if gaxis in by_axis:
                r = by_axis[gaxis]
                verdicts.append(f"{device} {r.bias.slope:+.2g} ± {r.bias.slope_se:.2g} deg/s per g_rms "
                                f"({r.bias.verdict})")
        lines.append(f"- **Vibration sensitivity of the {gaxis} gyro bias.** {join_words(verdicts)}.")
    else:
        lines.append("- **Vibration sensitivity** not computed: the manifest gives no `levels_grms`.")
    return "\n".join(lines)


def standard_error_sentence(stats: pd.DataFrame) -> str:
    """How much correlated samples inflate the standard error of the gyro means, from n and n_eff."""
    gyro = stats[stats["sensor"] == "gyro"]
    if gyro.empty:
        return ""
    share = gyro["n_eff"] / gyro["n"]
    inflation = np.sqrt(1.0 / share)
    return (f"Neighbouring samples are correlated: over the gyro axes and tests, n_eff is "
            f"{span_text(100 * share.min(), 100 * share.max(), '.3g', ' %')} of the sample count, so the standard "
            f"error of a mean, std/√n_eff, is {span_text(inflation.min(), inflation.max(), '.1f', '×')} the naive "
            "std/√n.")


def left_out_sentence(data, axis: str) -> str:
    """What this run's sensors leave out of the chapter ("" when every section applies)."""
    gyro = sensor_axes(data, "gyro")
    parts = []
    if not gyro:
        parts.append("This run has **no gyro**, so the gyro tables and figures (mean and std, running std, angle "
                     "drift, gyro spectra, vibration sensitivity) are left out; the accelerometer sections remain.")
    elif axis not in gyro:
        parts.append(f"No gyro of this run carries the vibrated axis {axis}, so the gyro spectrum on that axis is left "
                     f"out and the sentences speak of the axes there are ({', '.join(gyro)}).")
    missing = [d for d in data.devices if "gyro" in data.sensors(d) and "accel" not in data.sensors(d)]
    if missing:
        parts.append(f"{join_words(missing)} {'has' if len(missing) == 1 else 'have'} no accelerometer, so "
                     f"{'it is' if len(missing) == 1 else 'they are'} left out of the g_rms tables and of the segment "
                     "cross-check.")
    return " ".join(parts)


def running_std_sentence(window: int, step: int, fs: float) -> str:
    """The running-std window and step in samples and in seconds at this run's rate."""
    return (f"Windows of {window} samples ({window / fs:.3g} s at this run's {fs:.4g} Hz), moved on by {step} samples "
            f"({step / fs:.3g} s).")



#: Each kind's chapter heading, and the overview's one sentence that differs between them (what the shaker drives).
KIND_HEADINGS = {"sine": "Chapter 3 — Sine sweep", "random": "Chapter 4 — Random vibration"}
KIND_DRIVES = {
    "sine": ("For a **sine sweep** the table drives a constant-amplitude sine whose frequency sweeps through the "
             "test band; each run is one sweep at one level."),
    "random": ("For **random vibration** the table drives broadband noise shaped to a test spectrum; each run holds "
               "one overall level (g_rms) for a set time."),
}

_WHY = ("**Overview.** A gyro on a spacecraft or a vehicle is shaken by its reaction wheels, fans, pumps and "
        "engines, and at launch by far more. A gyro that reads a different bias, or more noise, while it is "
        "shaken passes that error straight into the attitude estimate. A vibration test shakes the IMU at "
        "known levels along one axis, with quiet time between the runs, and compares each run with the quiet "
        "time. ")

_WHAT = ("This chapter analyses any such run of the manifest, for whatever its devices carry (a gyro, an "
         "accelerometer or both, each with one to three axes; the runs are found from an accelerometer on the "
         "shaken axis):\n"
         "\n"
         "- the runs and the quiet stretches are **found from the data** (the energy of the accelerometer on "
         "the shaken axis), not from row numbers;\n"
         "- the angle drift is integrated on the **real time steps**, not an assumed constant step;\n"
         "- spectra are **Welch power spectral densities with units**, and the chapter says plainly what a log "
         "sampled at this run's rate can and cannot show of the shaker's band;\n"
         "- every mean carries a **standard error** that accounts for correlated samples, and whether "
         "vibration moves the gyro bias is answered by a **regression on the excitation level** with an "
         "uncertainty.\n"
         "\n"
         "Outline: parameters → load and timing → segments → the tests → tables and figures (raw data, mean "
         "and std, running std, angle drift, spectra, sensitivity) → summary.")


def overview_markdown(kind: str) -> str:
    """The chapter's heading and overview for a run of ``kind`` (``"sine"`` or ``"random"``), in Markdown."""
    return f"# {KIND_HEADINGS[kind]}\n\n{_WHY}{KIND_DRIVES[kind]}\n\n{_WHAT}"
