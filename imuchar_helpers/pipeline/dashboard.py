"""The front page's tables, computed from the runs' metrics.json: the dashboard and the devices side by side.

Every cell comes from a metrics file or a datasheet; a quantity a chapter did
not produce (not built yet, not resolved by the data) shows as "—" with the
reason where there is one.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from imuchar_helpers.analysis.noise_terms import NO_VALUE, verdict
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.datasheets import load_datasheet
from imuchar_helpers.io.manifest import Run
from imuchar_helpers.metrics import AxisMetrics, RunMetrics, read_metrics
from imuchar_helpers.terms import Term

DASH = NO_VALUE
#: Joins lines within one table cell; the HTML writer turns it into <br>.
LINE_BREAK = " ⏎ "
#: (metrics key, datasheet field, label) of the gyro noise terms on the dashboard.
GYRO_TERMS = (
    ("arw_deg_rt_hr", "gyro_arw_deg_rt_hr", "ARW [deg/√h]"),
    ("bias_instability_deg_hr", "gyro_bias_instability_deg_hr", "bias instability [deg/h]"),
    ("rrw_deg_hr_rt_hr", "gyro_rrw_deg_hr_rt_hr", "RRW [deg/h/√h]"),
)
#: The same for the accelerometer terms (IEEE 952 B in mg, whatever convention the datasheet file used).
ACCEL_TERMS = (
    ("vrw_m_s_rt_hr", "accel_vrw_m_s_rt_hr", "VRW [m/s/√h]"),
    ("bias_instability_mg", "accel_bias_instability_mg", "accel bias instability [mg]"),
)


_CHECKED: dict = {}


def checked_metrics(out_root: Path, run: Run) -> tuple[RunMetrics, str | None]:
    """(the run's metrics.json checked against the metrics contract and the run's id, why it is not shown).

    Empty (nothing measured) when not built yet, and when the file is unreadable, breaks the contract (NaN, a
    wrong ``format_version``, a bad key) or names another run: then the reason is the second item, so one
    bad run is one error line on the front page and never stops it.
    """
    path = Path(out_root) / run.id / "metrics.json"
    try:
        st = path.stat()
    except OSError:
        return RunMetrics.empty(), None
    key = (str(path), run.id, st.st_mtime_ns, st.st_size, st.st_ino)
    if key not in _CHECKED:
        try:
            metrics = read_metrics(path)
            problem = None if metrics.run_id == run.id else (
                f"{path}: names run {metrics.run_id!r}, not {run.id!r} (copied from another run?); run make report "
                "again to merge it from this run's chapters")
        except ImucharError as exc:
            metrics, problem = None, str(exc)
        _CHECKED.clear() if len(_CHECKED) > 256 else None
        _CHECKED[key] = (metrics if problem is None else RunMetrics.empty(), problem)
    return _CHECKED[key]


def load_metrics(out_root: Path, run: Run) -> RunMetrics:
    """The run's metrics.json, checked; empty (nothing measured) when not built yet or not shown
    (:func:`checked_metrics`).
    """
    return checked_metrics(out_root, run)[0]


def withdrawn_note(metrics: RunMetrics) -> str:
    """"02_allan_variance failed: its numbers are withdrawn" for the chapters whose numbers a run's row lacks."""
    failed = [c for c, state in sorted(metrics.chapters.items()) if state == "failed"]
    stale = [c for c, state in sorted(metrics.chapters.items()) if state == "stale"]
    notes = []
    if failed:
        notes.append(f"{', '.join(failed)} failed: numbers withdrawn")
    if stale:
        notes.append(f"{', '.join(stale)} built from another version of the input: left out, rebuilt next")
    return "; ".join(notes)


def _term_text(term: Term | None) -> str:
    if term is None:
        return DASH
    if term.value is None:
        upper = term.upper
        return f"not resolved (< {upper:.3g})" if upper is not None else "not resolved"  # the chapter gives the reason
    lower, upper = term.lower, term.upper
    bounds = f" [{lower:.3g}, {upper:.3g}]" if lower is not None and upper is not None else ""
    return f"{term.value:.3g}{bounds}"


def _datasheets(run: Run) -> dict:
    sheets = {}
    for device, path in run.datasheets.items():
        try:
            sheets[device] = load_datasheet(path)
        except Exception:  # a broken datasheet shows as missing here; its own chapter reports the error
            sheets[device] = None
    return sheets


def model_fit_text(entry: AxisMetrics | None) -> str:
    """The selected noise model's fit in words for one axis: "fits (p = 0.4)" or what not to trust and where."""
    model = entry.noise_model if entry else None
    quality = model.fit_quality if model else None
    if not quality:
        return DASH
    p = quality.p_value
    p_text = f"p = {p:.2g}" if isinstance(p, (int, float)) else "p unknown"
    if model.published_source == "slope":
        why = "no model follows the curve" if model.distrusted else "as the manifest asks"
        head = "fits" if quality.adequate else "does NOT fit"
        return LINE_BREAK.join([f"{head} ({p_text})", f"terms are the slope method's ({why})"])
    if quality.adequate:
        return f"fits ({p_text})"
    if model.trust_level == "approximate":
        misfit = model.trust.band_misfit
        within = (f"within {100 * misfit:.0f} % of the curve's band" if isinstance(misfit, (int, float))
                  else "close to the curve")
        return LINE_BREAK.join([f"approximate ({p_text}): {within}", "intervals include the model's error"])
    ranges = ", ".join(f"{a:.3g} s" if f"{a:.3g}" == f"{b:.3g}" else f"{a:.3g}–{b:.3g} s" for a,
                       b in quality.misfit_tau_s)
    distrust = ", ".join(model.distrust) or "any term"
    return LINE_BREAK.join([f"does NOT fit ({p_text})" + (f" at τ = {ranges}" if ranges else ""), "do not trust "
                                                                                                  f"{distrust}"])


def _term_cells(entry: AxisMetrics | None, sheet, terms) -> dict:
    row = {}
    for key, field, label in terms:
        datasheet = getattr(sheet, field, None) if sheet else None
        term = entry.term(key) if entry else None
        lines = [_term_text(term)]
        if datasheet is not None:
            lines.append(f"datasheet {datasheet:g}")
        if term is not None and term.resolved:
            lines.append(verdict(term.to_json(), datasheet))
        row[label] = LINE_BREAK.join(lines)
    return row


def dashboard(runs: list[Run], out_root: Path) -> pd.DataFrame:
    """One row per static run, device, sensor and axis: bias, std, the published noise terms against the datasheet,
    whether the selected noise model fits, and (gyros) the vibration sensitivity.
    """
    sensitivity: dict[str, dict] = {}
    for run in runs:
        if run.kind in ("sine", "random"):
            for device, axes in load_metrics(out_root, run).sensitivity.items():
                for axis, entry in axes.items():
                    sensitivity.setdefault(device, {}).setdefault(axis, []).append((run.kind, entry))
    rows = []
    for run in (r for r in runs if r.kind == "static"):
        metrics = load_metrics(out_root, run)
        sheets = _datasheets(run)
        note = withdrawn_note(metrics)
        for device in metrics.devices:
            sheet = sheets.get(device)
            for sensor, terms, unit in (("gyro", GYRO_TERMS, "deg/s"), ("accel", ACCEL_TERMS, "m/s²")):
                for axis, entry in metrics.axes_of(device, sensor).items():  # the axes the device carries
                    if entry.bias is None and not any(entry.term(key) for key, _, _ in terms):
                        continue
                    row = {"run": run.id + (LINE_BREAK + note if note else ""), "device": device, "sensor": sensor,
                           "axis": axis, "bias": f"{entry.bias:+.5f} {unit}" if entry.bias is not None else DASH,
                           "std": f"{entry.std:.5f} {unit}" if entry.std is not None else DASH}
                    row |= _term_cells(entry, sheet, terms)
                    row["noise model"] = model_fit_text(entry)
                    if sensor == "gyro":
                        vib = sensitivity.get(device, {}).get(axis, [])
                        row["vibration sensitivity [deg/s per g_rms]"] = "; ".join(
                            f"{kind}: {e.bias_slope_deg_s_per_grms:+.2g} ± {e.bias_slope_se:.2g} ({e.verdict})"
                            for kind, e in vib if e.bias_slope_deg_s_per_grms is not None) or DASH
                    rows.append(row)
    if not rows:
        return pd.DataFrame()
    frame = pd.DataFrame(rows).fillna(DASH)
    order = ["run", "device", "sensor", "axis", "bias", "std"] + [label for _, _, label in GYRO_TERMS + ACCEL_TERMS] + [
        "noise model", "vibration sensitivity [deg/s per g_rms]"]
    return frame[[c for c in order if c in frame.columns]]


def model_fit_summary(runs: list[Run], out_root: Path) -> list[str]:
    """Per static run and device, one sentence: does the selected noise model fit every axis,
    and if not, where and what not to trust.
    """
    lines = []
    for run in (r for r in runs if r.kind == "static"):
        for device, sensors in load_metrics(out_root, run).devices.items():
            bad, total = [], 0
            for sensor, axes in sensors.items():
                for axis, entry in axes.items():
                    if entry.noise_model is None or entry.noise_model.adequate is None:
                        continue
                    total += 1
                    if not entry.noise_model.adequate:
                        bad.append(f"{sensor} {axis} (do not trust "
                                   f"{', '.join(entry.noise_model.distrust) or 'any term'})")
            if not total:
                continue
            if bad:
                lines.append(f"{run.id}, {device}: the noise model does not fit on {len(bad)} of {total} axes: "
                             f"{'; '.join(bad)}.")
            else:
                lines.append(f"{run.id}, {device}: the noise model fits on all {total} axes.")
    return lines


def device_comparison(runs: list[Run], out_root: Path) -> pd.DataFrame:
    """Per device and run: the axis-averaged gyro std and the median noise terms (a quick side-by-side)."""
    rows = []
    for run in runs:
        metrics = load_metrics(out_root, run)
        for device in metrics.devices:
            gyro = metrics.axes_of(device, "gyro")
            stds = [entry.std for entry in gyro.values() if entry.std is not None]
            row = {"device": device, "run": run.id, "kind": run.kind,
                   "gyro std, mean of axes [deg/s]": f"{sum(stds) / len(stds):.5f}" if stds else DASH}
            for key, _, label in GYRO_TERMS:
                values = sorted(t.value for entry in gyro.values() if (t := entry.term(key)) is not None and t.resolved)
                row[f"{label}, median of axes"] = f"{values[len(values) // 2]:.3g}" if values else DASH
            rows.append(row)
        for device, axes in metrics.sensitivity.items():
            slopes = [e.bias_slope_deg_s_per_grms for e in axes.values() if e.bias_slope_deg_s_per_grms is not None]
            quiet = metrics.vibration_stats("quiescent", device, "gyro")
            stds = [stat.std for stat in quiet.values() if stat.std is not None]
            if slopes or stds:
                rows.append({"device": device, "run": run.id, "kind": run.kind,
                             "gyro std, mean of axes [deg/s]":
                                 f"{sum(stds) / len(stds):.5f} (quiescent)" if stds else DASH,
                             "largest |bias sensitivity| [deg/s per g_rms]":
                                 f"{max(abs(s) for s in slopes):.2g}" if slopes else DASH})
    frame = pd.DataFrame(rows)
    return frame.sort_values(["device", "run"]).fillna(DASH) if not frame.empty else frame
