"""Chapter 5's tables and sentences: views of what :mod:`imuchar_helpers.chapters.model` computes.

Nothing here simulates or estimates: each function reshapes the device models,
simulations and round-trip tables of :func:`~imuchar_helpers.chapters.model.analyse_model`
into a table for display or a sentence whose every number comes from them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.gyro_model import ARW_PER_N
from imuchar_helpers.analysis.windowed import block_mean_std
from imuchar_helpers.chapters.model import (
    CONFIDENCE,
    MODEL_TERMS,
    TERMS,
    DeviceModel,
    gyroparams_equivalent,
    measured_gyroparams,
    published_agreement,
)
from imuchar_helpers.metrics import RunMetrics
from imuchar_helpers.units import AXES


def round_trip_summary(tables: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Pass counts per device, source and estimator, from one or more :func:`round_trip_table` results."""
    table = pd.concat(list(tables), ignore_index=True)
    grouped = table.groupby(["device", "source", "estimator"], sort=False)
    summary = grouped.agg(checks=("pass", "size"), passed=("pass", "sum"))
    summary["not resolved"] = grouped["verdict"].apply(lambda v: int(v.str.startswith("not resolved").sum()))
    summary["failed"] = summary["checks"] - summary["passed"]
    failed = table[~table["pass"]]
    summary["failures"] = [
        ", ".join(f"{r.axis} {r.term}"
                  for r in failed[(failed.device == d) & (failed.source == s) & (failed.estimator == e)].itertuples())
        or "none"
        for d, s, e in summary.index
    ]
    return summary


def round_trip_sentence(table: pd.DataFrame) -> str:
    """A Markdown paragraph on the round trip, from its table."""
    n = len(table)
    passed = int(table["pass"].sum())
    unresolved = int(table["verdict"].str.startswith("not resolved").sum())
    estimator = ", ".join(table["estimator"].unique())
    text = (
        f"With the **{estimator}** estimator, {passed} of {n} terms pass: the value in the simulated record lies "
        f"within the {100 * CONFIDENCE:.0f} % bounds of the value recovered from it. If the bounds were exact, about "
        f"{(1 - CONFIDENCE) * n:.1f} of {n} independent checks would fail by chance."
    )
    if unresolved:
        text += (f" {unresolved} of the passes are terms the estimator did not resolve, "
                 "whose upper bound covers the input.")
    failed = table[~table["pass"]]
    if len(failed):
        items = "; ".join(
            f"{r.device} {r.source} {r.axis} {r.term}: expected {r.expected:.4g}, recovered "
            + (f"{r.recovered:.4g} [{r.lower:.4g}, {r.upper:.4g}]" if not np.isnan(r.recovered)
               else f"none (≤ {r.upper:.4g})")
            + f" {r.unit} ({r.verdict})"
            for r in failed.itertuples()
        )
        text += f" Failures: {items}."
    return text


def params_table(models: Sequence[DeviceModel]) -> pd.DataFrame:
    """The simulated parameters of every device and source, one row per quantity, one column per axis."""
    rows = []
    for model in models:
        for source in model.sources:
            p = model.params[source]
            for name, unit, values in (
                ("ARW", "deg/√h", p.arw_deg_rt_hr),
                ("bias instability", "deg/h", p.bias_instability_deg_hr),
                ("RRW", "deg/h/√h", p.rrw_deg_hr_rt_hr),
                ("constant bias", "deg/s", p.constant_bias_deg_s),
                ("range", "±deg/s", (p.range_deg_s,) * 3 if p.range_deg_s is not None else (np.nan,) * 3),
                ("LSB", "deg/s", (p.resolution_deg_s,) * 3),
                ("dynamics fn", "Hz", (p.natural_frequency_hz,
                                       ) * 3 if p.natural_frequency_hz is not None else (np.nan,) * 3),
            ):
                rows.append({"device": model.device, "source": source, "quantity": name, "unit": unit,
                             **{axis: float(v) for axis, v in zip(AXES, values) if axis in model.axes}})
    return pd.DataFrame(rows).set_index(["device", "source", "quantity", "unit"])


def gyroparams_table(models: Sequence[DeviceModel]) -> pd.DataFrame:
    """:func:`gyroparams_equivalent` of every device and source as a table (x, y, z columns; SI units)."""
    units = {"NoiseDensity": "(rad/s)/√Hz", "BiasInstability": "rad/s", "RandomWalk": "(rad/s)·√Hz",
             "ConstantBias": "rad/s", "MeasurementRange": "rad/s", "Resolution": "(rad/s)/LSB",
             "AxesMisalignment": "% (diagonal)", "AccelerationBias": "(rad/s)/(m/s²)"}
    rows = []
    for model in models:
        for source in model.sources:
            exported = measured_gyroparams(model) if source == "measured" else None
            values = gyroparams_equivalent(model.params[source]) if exported is None else {
                name: exported[name] for name in units if name in exported}
            if exported is not None:
                values["AccelerationBias"] = gyroparams_equivalent(model.params[source])["AccelerationBias"]
            for name, value in values.items():
                if name == "AxesMisalignment":
                    value = [value[i][i] for i in range(3)]
                values = value if isinstance(value, list) else [value] * 3
                rows.append({"device": model.device, "source": source, "property": name, "unit": units[name],
                             **{axis: float(v) for axis, v in zip(AXES, values) if axis in model.axes}})
    return pd.DataFrame(rows).set_index(["device", "source", "property", "unit"])


def published_model_table(models: Sequence[DeviceModel]) -> pd.DataFrame:
    """Every term of the published model per device and axis, and whether the measured simulation carries it.

    One row per term of :data:`~imuchar_helpers.chapters.model.MODEL_TERMS` and per Gauss-Markov process: the
    value chapter 2 published (metrics), the value simulated, and "simulated" or why not.
    """
    rows = []
    for model in models:
        if not model.published:
            continue
        p = model.params["measured"]
        for axis in model.axes:
            i = AXES.index(axis)
            for key, (symbol, name, unit, _) in MODEL_TERMS.items():
                term = model.published[axis].get(key)
                simulated = float(getattr(p, key)[i])
                value = None if term is None else term.value
                status = "simulated" if value is not None else (
                    next((t.split(": ", 1)[1] for t in model.left_out
                          if t.startswith(f"{axis} ") and f"({symbol})" in t),
                         "not in the selected model: left out"))
                rows.append({"device": model.device, "axis": axis, "term": f"{name} ({symbol})", "unit": unit,
                             "published": np.nan if value is None else float(value), "simulated": simulated,
                             "status": status})
            for k, (sigma, tau_c) in enumerate(p.gauss_markov[i], start=1):
                rows.append({"device": model.device, "axis": axis, "term": f"Gauss-Markov {k} σ", "unit": "deg/h",
                             "published": 3600.0 * sigma, "simulated": 3600.0 * sigma, "status": "simulated"})
                rows.append({"device": model.device, "axis": axis, "term": f"Gauss-Markov {k} τc", "unit": "s",
                             "published": tau_c, "simulated": tau_c, "status": "simulated"})
    return pd.DataFrame(rows).set_index(["device", "axis", "term", "unit"]) if rows else pd.DataFrame()


AGREEMENT_NOTE = (
    "**One model.** The measured set's simulated Allan deviation against the published model's own (every term, the "
    "Gauss-Markov processes and the output quantizer's LSB²/12 included), over the τ the Allan chapter fitted, up to a "
    "tenth of the record: the simulation reproduces the published model when the model's curve lies inside the "
    f"simulated point's {100 * CONFIDENCE:.0f} % confidence interval at about {100 * CONFIDENCE:.0f} % of the τ or "
    "more. Where the measured curve departs from both, the published model does (its fit is judged in the Allan "
    "chapter), not the simulator."
)


def model_agreement_table(models: Sequence[DeviceModel], simulations: Mapping) -> pd.DataFrame:
    """:func:`~imuchar_helpers.chapters.model.published_agreement` as a table, one row per device and axis."""
    rows = [{"device": r["device"], "axis": r["axis"], "τ from [s]": r["tau_s"][0], "τ to [s]": r["tau_s"][1],
             "points": r["points"], "inside the sim's band": r["inside_band"],
             "largest |sim/model − 1|": r["largest_rel_error"],
             "median |sim/model − 1|": r["median_rel_error"], "Gauss-Markov terms": r["gauss_markov_terms"]}
            for r in published_agreement(models, simulations)]
    return pd.DataFrame(rows).set_index(["device", "axis"]) if rows else pd.DataFrame()


def left_out_markdown(models: Sequence[DeviceModel]) -> str:
    """What the measured simulation leaves out of the published model or the export, and why, as a Markdown list."""
    lines = []
    for model in models:
        if not model.published:
            lines.append(f"- **{model.device}**: the Allan chapter's model is not available, so the measured set holds "
                         "the slope method's N, B and K only (no quantization Q, ramp R or Gauss-Markov term).")
            continue
        lines.append(f"- **{model.device}**: {model.resolution_note}." + (
            "" if model.left_out else " Every term of the published model is simulated."))
        lines += [f"  - {text}" for text in model.left_out]
        if model.fit_tau_s:
            ranges = ", ".join(f"{axis} {lo:.3g}–{hi:.3g} s" for axis, (lo, hi) in model.fit_tau_s.items())
            lines.append(f"  - The published model was fitted over τ = {ranges}: outside that range the measured curve "
                         "is not what the model describes (below it, for instance, a part's own low-pass filter and "
                         "decimation), so there the simulation follows the model's terms, not the data.")
        p = model.params["measured"]
        beyond = [name for name, present in (("the angle quantization Q", any(p.quantization_deg)),
                                             ("the rate ramp R", any(p.rate_ramp_deg_hr2)),
                                             ("Gauss-Markov processes", any(p.gauss_markov))) if present]
        if beyond:
            lines.append(f"  - MATLAB's `gyroparams` has no property for {' or '.join(beyond)}: simulated here, listed "
                         "in the table above, and absent from `gyroparams.m` (its header names the selected model).")
    return "\n".join(lines)


def std_comparison_table(models: Sequence[DeviceModel], simulations: Mapping, data) -> pd.DataFrame:
    """Sample std per axis: the run against each simulation, with the white-noise check σ ≈ N·√fs.

    Columns ``measured`` and ``sim <source>`` are deg/s; ``ARW from std`` is
    the ARW a purely white record of that std would have, 60·σ/√fs deg/√h.
    """
    rows = []
    for model in models:
        own = data.data_for(model.device)  # the device's own clock
        fs = float(own.sample_rate_hz)
        gyro = own.channels[model.device]["gyro"]
        measured = np.array([block_mean_std(gyro[axis].to_numpy(float))[1] for axis in model.axes])
        for i, axis in enumerate(model.axes):
            row = {"device": model.device, "axis": axis, "measured std (deg/s)": float(measured[i]),
                   "measured: ARW from std (deg/√h)": ARW_PER_N * float(measured[i]) / math.sqrt(fs)}
            for source, sim in simulations[model.device].items():
                row[f"sim {source} std (deg/s)"] = float(sim.std_deg_s[i])
            rows.append(row)
    return pd.DataFrame(rows).set_index(["device", "axis"])


def overlay_sentence(model: DeviceModel, simulations: Mapping) -> str:
    """Where the simulated curves sit against the measured one: median ratio σ_sim/σ_measured
    below and above τ = 10 s.
    """
    parts = []
    measured = model.adev
    for source, sim in simulations.items():
        common = np.intersect1d(np.round(sim.adev.tau_s, 9), np.round(measured.tau_s, 9))
        if common.size == 0:
            parts.append(f"the {source} simulation shares no τ with the measured curve")
            continue
        pick_sim = np.isin(np.round(sim.adev.tau_s, 9), common)
        pick_meas = np.isin(np.round(measured.tau_s, 9), common)
        ratio = sim.adev.adev[pick_sim] / measured.adev[pick_meas]
        short = common <= 10.0
        texts = []
        for name, mask in (("τ ≤ 10 s", short), ("τ > 10 s", ~short)):
            if mask.any():
                texts.append(f"{np.median(ratio[mask]):.2f}× on {name}")
        parts.append(f"the **{source}** simulation lies at {' and '.join(texts)}")
    return (f"**{model.device}**, σ_simulated / σ_measured (median over the axes and the τ of each range): "
            + "; ".join(parts) + ".")


def sources_sentence(models: Sequence[DeviceModel], metrics: RunMetrics | Mapping | None) -> str:
    """Where each device's two parameter sets come from, as a Markdown list."""
    lines = []
    if metrics is None:
        lines.append(
            "The Allan chapter's values are **not available** for this run (no `metrics/02_allan_variance.json` in the "
            "report folder), so this chapter computed the measured noise terms itself, with the same Allan helpers "
            "(slope method)."
        )
    for model in models:
        if model.datasheet is not None:
            sheet = (f"datasheet `{Path(model.datasheet.path).name}` "
                     f"({model.datasheet.model}; source: {model.datasheet.source})")
        else:
            sheet = "**no datasheet** in the run's manifest, so this device is simulated from its measured values only"
        off = [f"{axis} {TERMS[key][1]}" for axis in model.axes for key in TERMS
               if model.measured_terms[axis][key].get("value") is None]
        text = f"- **{model.device}**: {sheet}. Measured noise terms from {model.measured_from}."
        if model.grid_note:
            text += f" For the measured Allan curve shown below, {model.grid_note}."
        if off:
            text += (" Switched off in the measured set because the Allan analysis did not resolve them: "
                     + ", ".join(off)
                     + " (the reasons are in the model's notes, metrics `model` → device → `input` → `measured` → "
                       "`notes`).")
        lines.append(text)
    return "\n".join(lines)


def overlay_results(model: DeviceModel, simulations: Mapping) -> dict:
    """``{label: AllanResult}`` for :func:`imuchar_helpers.plotting.allan.plot_allan`:
    measured first, then each simulation.
    """
    out = {f"{model.device} measured": model.adev}
    out.update({f"{model.device} sim from {source}": sim.adev for source, sim in simulations.items()})
    return out


def styled(frame: pd.DataFrame):
    """A table for display: floats to 4 significant digits, NaN and None as "–"."""
    def cell(value):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return "–"
        if isinstance(value, (float, np.floating)):
            return f"{value:.4g}"
        return value
    return frame.style.format(cell)


def chapter_summary(tables: Mapping, estimator: str, models: Sequence[DeviceModel],
                    simulations: Mapping | None = None) -> str:
    """The chapter's summary as a Markdown list, from its results."""
    lines = []
    for name, table in tables.items():
        marker = " (the estimator chosen)" if name == estimator else ""
        lines.append(f"- Round trip with the **{name}** estimator{marker}: {int(table['pass'].sum())} of {len(table)} "
                     f"terms inside their {100 * CONFIDENCE:.0f} % bounds.")
    if simulations is not None:
        lines += [f"- {overlay_sentence(m, simulations[m.device])}" for m in models]
    no_sheet = [m.device for m in models if "datasheet" not in m.params]
    if no_sheet:
        lines.append(f"- {', '.join(no_sheet)}: no datasheet, simulated from the measured values only.")
    return "\n".join(lines)

