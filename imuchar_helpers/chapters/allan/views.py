"""The Allan chapter's tables and sentences, as views of its analyses
(:func:`~imuchar_helpers.chapters.allan.analyse_run`).
"""

from __future__ import annotations

import math

import pandas as pd

from imuchar_helpers.analysis.noise_model import methods_note
from imuchar_helpers.analysis.noise_terms import report_terms, verdict
from imuchar_helpers.analysis.windowed import block_mean_std
from imuchar_helpers.chapters.allan.analysis import record_s
from imuchar_helpers.chapters.allan.checks import cell_text, disagreements, distrust, fit_words, tau_ranges_text
from imuchar_helpers.chapters.allan.names import SENSOR_WORD, TERM_WORD, TERMS
from imuchar_helpers.chapters.allan.terms import inflation_text, publish_reason
from imuchar_helpers.chapters.short_record import is_short, length_text
from imuchar_helpers.io.reading import RunData
from imuchar_helpers.io.records import RunParts

#: Terms every table shows; Q and R only where some axis resolves them.
_ALWAYS = {"N", "B", "K"}
#: Gauss-Markov σ of a gyro (deg/s) and an accelerometer (m/s²) in report units.
_GM_REPORT = {"gyro": (3600.0, "deg/h"), "accel": (1.0 / 9.80665e-3, "mg")}


def _shown_terms(analyses: dict, sensor: str) -> tuple:
    """The report terms a table shows: N, B, K always, Q and R where some axis of some device resolves them."""
    resolved = {symbol for (d, s), a in analyses.items() if s == sensor for t in a.selected
                for symbol in ("Q", "R") if t[symbol].resolved}
    return tuple(entry for entry in TERMS[sensor] if entry[1] in _ALWAYS | resolved)


def _gm_cells(model, sensor: str) -> str:
    scale, unit = _GM_REPORT[sensor]
    parts = [f"σ {gm.value * scale:.3g} [{gm.lower * scale:.3g}, {gm.upper * scale:.3g}] {unit}, "
             f"τc {gm.tau_c_s:.3g} [{gm.tau_c_lower_s:.3g}, {gm.tau_c_upper_s:.3g}] s" for gm in model.gauss_markov]
    return "; ".join(parts) if parts else "none selected"


def _axis_frame(analyses: dict, sensor: str, make_row) -> pd.DataFrame:
    """One row per device and axis of ``sensor``: ``make_row(analysis, i)`` after the device and axis,
    indexed by both.
    """
    rows = [{"device": device, "axis": axis} | make_row(analysis, i)
            for (device, s), analysis in analyses.items() if s == sensor for i, axis in enumerate(analysis.axes)]
    return pd.DataFrame(rows).set_index(["device", "axis"]) if rows else pd.DataFrame()


def model_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """The published model per device and axis: each term's value [lower, upper] (68 %),
    the Gauss-Markov terms and the fit.
    """
    shown = _shown_terms(analyses, sensor)

    with_lines = any(m.lines for (_, s), a in analyses.items() if s == sensor for m in a.model)

    def row(analysis, i):
        report = report_terms(analysis.selected[i])
        lines = {"periodic lines": line_cells(analysis.model[i], sensor)} if with_lines else {}
        return {label: cell_text(report[key]) for key, _, label in shown} | {
            "Gauss-Markov": _gm_cells(analysis.model[i], sensor)} | lines | {"fit": fit_words(analysis.model[i])}

    return _axis_frame(analyses, sensor, row)


def line_cells(model, sensor: str) -> str:
    """A model's periodic lines: frequency and amplitude [68 % interval], in deg/h (gyro) or mg (accelerometer)."""
    scale, unit = _GM_REPORT[sensor]
    return "; ".join(f"{line.freq_hz:.4g} Hz, {line.value * scale:.3g} [{line.lower * scale:.3g}, "
                     f"{line.upper * scale:.3g}] {unit}" for line in model.lines) or "none"


def lines_notes(analyses: dict) -> list[str]:
    """One sentence per axis whose model carries periodic lines: where they are and why they are not noise terms."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            model = analysis.model[i]
            if model.lines:
                notes.append(f"{device} {SENSOR_WORD[sensor]} {axis}: {line_cells(model, sensor)} (amplitude of the "
                             "sinusoid of the same power). Found in the spectrum and fitted beside the noise terms, so "
                             "that N, B and the Gauss-Markov terms are read without the line's hump near τ ≈ 0.37/f. "
                             "A line is a disturbance of the bench or of the part's electronics, not a noise a filter "
                             "models: no export carries it, and the overbound leaves it as fitted.")
    return notes


def slope_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """The slope method (IEEE 952's graphical cross-check) per device and axis,
    beside whether it agrees with the model.
    """
    found = disagreements(analyses)
    shown = [(key, label) for key, symbol,
             label in TERMS[sensor] if symbol in _ALWAYS and key != "bias_instability_m_s2"]

    def row(analysis, i):
        slope = report_terms(analysis.slope[i])
        axis = analysis.axes[i]
        terms = [d["term"] for d in found if (d["device"], d["sensor"], d["axis"]) == (analysis.device, sensor, axis)]
        return {f"{label} slope": cell_text(slope[key]) for key, label in shown} | {
            "against the model": "; ".join(terms) + " disagree" if terms else "agrees within bounds"}

    return _axis_frame(analyses, sensor, row)


def terms_table(analyses: dict, sensor: str) -> pd.DataFrame:
    """Both views side by side: the published (selected-model) terms and the slope method's."""
    model, slope = model_table(analyses, sensor), slope_table(analyses, sensor)
    return model.join(slope) if not model.empty else model


def adequacy_notes(analyses: dict) -> list[str]:
    """One sentence per axis whose selected model does not fit: where, and which terms not to trust and why."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            model = analysis.model[i]
            if model.fit_quality.adequate:
                continue
            names = distrust(model)
            ranges = tau_ranges_text(model.fit_quality.misfit_tau_s) or "no single range"
            words = ", ".join(TERM_WORD.get(n, f"Gauss-Markov {n}") for n in names) or "every term"
            notes.append(f"{device} {SENSOR_WORD[sensor]} {axis}: the model does not fit "
                         f"(p = {model.fit_quality.p_value:.2g}); the curve leaves its band at τ = {ranges}. Do not "
                         f"trust {words}: {'it dominates' if len(names) == 1 else 'they dominate'} the model there, so "
                         f"{'its value absorbs' if len(names) == 1 else 'their values absorb'} a feature no term of "
                         "the model makes.")
    return notes


def resolution_table(analyses: dict) -> pd.DataFrame:
    """Quantization found in the data per device, sensor and axis: LSB, distinct levels, noise in LSB, warning."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            r = analysis.resolution[i]
            rows.append({"device": device, "sensor": sensor, "axis": axis, "LSB": r.lsb, "unit": r.unit,
                         "levels": r.levels, "noise [LSB]": r.noise_to_lsb, "warning": r.warning or ""})
    return pd.DataFrame(rows)


def overbound_table(analyses: dict) -> pd.DataFrame:
    """The overbounding model per device, sensor and axis: each term and its inflation over the best fit."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            report = report_terms(analysis.overbound_terms[i])
            row = {"device": device, "sensor": sensor, "axis": axis}
            for key, symbol, label in TERMS[sensor]:
                if report[key].value is None or key == "bias_instability_m_s2":
                    continue
                row[label] = f"{report[key].value:.3g}"
                factor = analysis.bound[i].inflation.get(symbol)
                if factor is not None:
                    row[f"{symbol} inflation"] = inflation_text(factor)
            for name, factor in analysis.bound[i].inflation.items():
                if name.startswith("GM"):
                    row[f"{name} inflation"] = inflation_text(factor)
            rows.append(row)
    return pd.DataFrame(rows).fillna("—")


def unresolved_reasons(analyses: dict) -> pd.DataFrame:
    """Why each published (selected-model) N, B or K is not a number."""
    rows = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            report = report_terms(analysis.selected[i])
            for key, symbol, label in TERMS[sensor]:
                term = report[key]
                if symbol in _ALWAYS and term.value is None and key != "bias_instability_mg":
                    rows.append({"device": device, "sensor": sensor, "axis": axis, "term": label,
                                 "reason": term.reason})
    return pd.DataFrame(rows)


#: (sensor, metrics key, datasheet attribute) compared with the datasheets.
DATASHEET_FIELDS = (
    ("gyro", "arw_deg_rt_hr", "gyro_arw_deg_rt_hr"),
    ("gyro", "bias_instability_deg_hr", "gyro_bias_instability_deg_hr"),
    ("gyro", "rrw_deg_hr_rt_hr", "gyro_rrw_deg_hr_rt_hr"),
    ("accel", "vrw_m_s_rt_hr", "accel_vrw_m_s_rt_hr"),
    ("accel", "bias_instability_mg", "accel_bias_instability_mg"),
)


def datasheet_table(analyses: dict, datasheets: dict) -> pd.DataFrame:
    """The published gyro and accelerometer terms against each device's datasheet: ratio and verdict.

    The datasheet column is IEEE 952's B whatever the file's convention; the
    ``as written`` column says what the datasheet printed (an ADI/ST/Bosch
    in-run bias stability is the Allan floor, 0.6643·B).
    """
    rows = []
    for (device, sensor), analysis in analyses.items():
        sheet = datasheets.get(device)
        if sheet is None:
            continue
        for i, axis in enumerate(analysis.axes):
            report = report_terms(analysis.selected[i])
            for s, key, field in DATASHEET_FIELDS:
                datasheet = getattr(sheet, field, None)
                if s != sensor or datasheet is None:
                    continue
                term = report[key]
                rows.append({"device": device, "sensor": sensor, "axis": axis, "term": key, "measured": term.value,
                             "lower": term.lower, "upper": term.upper, "datasheet": datasheet,
                             "ratio": term.value / datasheet if term.value is not None and datasheet else None,
                             "verdict": verdict(term.to_json(), datasheet), "as written": sheet.written(field) or ""})
    return pd.DataFrame(rows)


def std_arw_check(analyses: dict, data: RunData | RunParts) -> pd.DataFrame:
    """A consistency check of the std against the ARW: for white rate noise sampled at fs, σ ≈ N·√fs.

    Returns per device and gyro axis the ARW implied by the sample std
    (60·σ/√fs, deg/√h) beside the published ARW (selected model); a ratio well
    above 1 means the std holds more than white rate noise (high-frequency
    noise such as quantization or white angle noise, or slow drift).
    """
    rows = []
    for (device, sensor), analysis in analyses.items():
        if sensor != "gyro":
            continue
        gyro = data.values(device, "gyro")
        std = [block_mean_std(gyro[:, i])[1] for i in range(gyro.shape[1])]  # in blocks: no full-length temporary
        fs = data.data_for(device).sample_rate_hz  # the device's own clock's
        for i, axis in enumerate(analysis.axes):
            arw = report_terms(analysis.selected[i])["arw_deg_rt_hr"].value
            implied = 60.0 * std[i] / math.sqrt(fs)
            rows.append({"device": device, "axis": axis, "std [deg/s]": std[i], "ARW implied by std [deg/√h]": implied,
                         "ARW from Allan [deg/√h]": arw, "implied / Allan": implied / arw if arw else None})
    return pd.DataFrame(rows)


def _range_text(values, unit: str) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "not resolved"
    return f"{min(values):.3g}–{max(values):.3g} {unit}" if len(values) > 1 else f"{values[0]:.3g} {unit}"


def summary_markdown(analyses: dict, datasheets: dict) -> str:
    """A few sentences per device and sensor, every number from the analyses:
    the published terms and whether the model fits.
    """
    lines = []
    for (device, sensor), analysis in analyses.items():
        reports = [report_terms(t) for t in analysis.selected]
        n_axes = len(analysis.axes)
        parts = []
        for key, symbol, label in TERMS[sensor]:
            if symbol not in _ALWAYS or key == "bias_instability_m_s2":
                continue
            values = [r[key].value for r in reports]
            name, unit = label.split(" [")
            resolved = sum(v is not None for v in values)
            parts.append(f"{name} {_range_text(values, unit.rstrip(']'))}"
                         + (f" ({resolved} of {n_axes} axes)" if resolved < n_axes else ""))
        fits = [m.fit_quality.adequate for m in analysis.model]
        if all(fits):
            fit_text = "the selected model fits the measured curve on every axis"
        else:
            bad = [a for a, ok in zip(analysis.axes, fits) if not ok]
            fit_text = f"the selected model does **not** fit on axis {', '.join(bad)} (see the warnings above)"
        gm = sum(len(m.gauss_markov) for m in analysis.model)
        text = f"- **{device}** {SENSOR_WORD[sensor]}: " + "; ".join(parts) + f". {fit_text[0].upper() + fit_text[1:]}"
        if gm:
            text += f", with {gm} Gauss-Markov term{'s' if gm > 1 else ''} over its axes"
        sheet = datasheets.get(device)
        if sheet is not None:
            verdicts = []
            for s, key, field in DATASHEET_FIELDS:
                datasheet = getattr(sheet, field, None)
                if s == sensor and datasheet is not None:
                    verdicts.append(
                        f"{key.split('_')[0].upper() if key.startswith(('arw', 'vrw', 'rrw')) else 'bias instability'} "
                        f"{verdict(reports[0][key].to_json(), datasheet)}")
            if verdicts:
                text += f". Against the datasheet ({analysis.axes[0]} axis): " + ", ".join(verdicts)
        lines.append(text + ".")
    return "\n".join(lines)


OVERBOUND_NOTE = (
    "A Kalman filter propagates the noise it is told about: if its model is below the sensor's real noise at any "
    "averaging time, the filter grows over-confident there, rejects good measurements and drifts, which is why users "
    "of Kalibr, VINS and OpenVINS are told to inflate best-fit numbers by 10 to 20×. The overbound replaces that guess "
    "with the smallest inflation of the fitted terms whose Allan deviation stays at or above the measured curve's "
    "upper confidence bound at every fitted τ, so the filter is never told the sensor is better than the data show."
)


def publish_notes(analyses: dict) -> list[str]:
    """One sentence per axis whose legacy terms are the slope method's, not the model's, with why; and the fit range."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        for i, axis in enumerate(analysis.axes):
            why = publish_reason(analysis.model[i], analysis.publish)
            if why:
                notes.append(f"{device} {SENSOR_WORD[sensor]} {axis}: its ARW, bias instability and random walk are "
                             f"the slope method's readings, labelled so in every table and export, because {why}; no "
                             f"datasheet verdict rests on the model there.")
        if analysis.fit_tau_s is not None:
            notes.append(f"{device} {SENSOR_WORD[sensor]}: the model is fitted on τ = {analysis.fit_tau_s[0]:g}–"
                         f"{analysis.fit_tau_s[1]:g} s, as the manifest's fit_tau_s sets.")
    return notes


def _white_note(region, words: str, duration_s: float) -> str:
    """What a short record's white model explains on one axis, and what lies either side of it."""
    text = (f"white noise N alone explains τ = {region.low_tau_s:.3g}–{region.high_tau_s:.3g} s, where N/√τ lies "
            "inside the curve's 68 % band at every point: its N is published, and drawn over that span only.")
    if region.below_first:
        side = "under" if region.filter_below else "over"
        what = ("the sensor's own low-pass filter and decimation" if region.filter_below
                else "fast noise (quantization or the output chain) that a short record does not separate")
        text += (f" Below {region.low_tau_s:.3g} s the curve is not white noise: it lies {side} the white line "
                 f"({100 * abs(region.below_first):.0f} % at τ = {region.first_tau_s:.3g} s), {what}, which no term "
                 "here models; nothing is drawn there.")
    if region.above_last:
        text += (f" Above {region.high_tau_s:.3g} s it rises over the white line ({1 + region.above_last:.2g}× at "
                 f"τ = {region.last_tau_s:.3g} s): bias instability, random walk or ramp, which a "
                 f"{length_text(duration_s)} record does not resolve (their upper bounds, and the record that would "
                 "resolve them, are in the table below).")
    return (f"{words}: {text} The selection over every candidate chose {region.selection} on τ = "
            f"{region.selection_tau_s[0]:.3g}–{region.selection_tau_s[1]:.3g} s; it is not published.")


def short_record_notes(analyses: dict) -> list[str]:
    """One sentence per axis of a short record: the τ its white model explains, and what lies below and above."""
    notes = []
    for (device, sensor), analysis in analyses.items():
        duration_s = record_s(analysis)
        if not is_short(duration_s):
            continue
        for i, axis in enumerate(analysis.axes):
            region, words = analysis.white_region(i), f"{device} {SENSOR_WORD[sensor]} {axis}"
            if region is not None:
                notes.append(_white_note(region, words, duration_s))
            else:
                notes.append(f"{words}: no span of the curve follows white noise alone inside its band; the model "
                             f"drawn is the selection's ({analysis.model[i].terms.name}), and only N is published.")
    return notes


def warnings_markdown(analyses: dict) -> str:
    """Blockquotes for every axis whose model does not fit and every resolution warning ('' when there are none)."""
    lines = [f"> **Short record.** {note}" for note in short_record_notes(analyses)]
    lines += [f"> **The model does not fit.** {note}" for note in adequacy_notes(analyses)]
    lines += [f"> **Published from the slope method.** {note}" for note in publish_notes(analyses)]
    lines += [f"> **Periodic line.** {note}" for note in lines_notes(analyses)]
    for (device, sensor), analysis in analyses.items():
        for axis, r in zip(analysis.axes, analysis.resolution):
            if r.warning:
                lines.append(f"> **Quantization, {device} {SENSOR_WORD[sensor]} {axis}:** {r.warning}")
    return "\n>\n".join(lines)


def disagreement_markdown(analyses: dict) -> str:
    """The slope method against the published model, in words."""
    found = disagreements(analyses)
    if not found:
        return "The slope method agrees with the published model within their bounds on every term it resolves."
    return ("Where the slope method and the published model disagree beyond their bounds:\n\n"
            + "\n".join(f"- {d['text']}" for d in found))


def coverage_markdown() -> str:
    """The estimator's methods note with its Monte Carlo bias and coverage table
    (the one ``make validate`` last wrote).
    """
    return methods_note()
