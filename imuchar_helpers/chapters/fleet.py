"""The fleet chapter's data, tables and sentences: every unit of a lot side by side, the lot's statistics, its verdict.

Keeps ``notebooks/06_fleet.ipynb`` thin: the notebook calls :func:`load_lot`
and :func:`analyse_lot` once, shows the views built here and writes ``fleet.json``
with :func:`write_fleet` (the contract of :mod:`imuchar_helpers.fleet_metrics`).
The statistics are :mod:`imuchar_helpers.analysis.fleet`'s; the numbers come from
each unit's ``metrics.json`` (chapters 1 and 2) and its datasheet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from imuchar_helpers.analysis.fleet import MIN_UNITS, lot_term
from imuchar_helpers.analysis.noise_terms import NO_VALUE, verdict
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.fleet_metrics import FLEET_FORMAT_VERSION, check_fleet_written
from imuchar_helpers.io.datasheets import Datasheet, load_datasheet
from imuchar_helpers.io.manifest import Run, load_manifest, lot_slug, lots
from imuchar_helpers.io.outputs import ChapterOutputs
from imuchar_helpers.metrics import BIAS_KEYS, STD_KEYS, RunMetrics, read_metrics
from imuchar_helpers.terms import Term
from imuchar_helpers.units import AXES


@dataclass(frozen=True)
class FleetTerm:
    """One term of the fleet chapter: its metrics key, label, the scale it is analysed on, its datasheet field."""

    key: str
    label: str
    scale: str
    datasheet_field: str | None = None


#: The lot's document, beside its chapter's page (the front page reads it).
FLEET_FILE = "fleet.json"
#: The fleet chapter's name (its tables are ``tables/06_fleet_<name>.csv``).
FLEET_CHAPTER = "06_fleet"
#: The terms compared across units, per sensor, in table order.
FLEET_TERMS = {
    "gyro": (FleetTerm("bias_deg_s", "bias [deg/s]", "linear"), FleetTerm("std_deg_s", "std [deg/s]", "log"),
             FleetTerm("arw_deg_rt_hr", "ARW [deg/√h]", "log", "gyro_arw_deg_rt_hr"),
             FleetTerm("bias_instability_deg_hr", "bias instability [deg/h]", "log", "gyro_bias_instability_deg_hr"),
             FleetTerm("rrw_deg_hr_rt_hr", "RRW [deg/h/√h]", "log", "gyro_rrw_deg_hr_rt_hr")),
    "accel": (FleetTerm("bias_m_s2", "bias [m/s²]", "linear"), FleetTerm("std_m_s2", "std [m/s²]", "log"),
              FleetTerm("vrw_m_s_rt_hr", "VRW [m/s/√h]", "log", "accel_vrw_m_s_rt_hr"),
              FleetTerm("bias_instability_mg", "bias instability [mg]", "log", "accel_bias_instability_mg"),
              FleetTerm("accel_random_walk_m_s2_rt_hr", "acceleration RW [m/s²/√h]", "log")),
}


@dataclass(frozen=True)
class Lot:
    """A lot's units: their manifest entries, metrics (empty where not built) and datasheets per device."""

    name: str
    slug: str
    runs: tuple[Run, ...]
    metrics: dict[str, RunMetrics]
    datasheets: dict[str, dict[str, Datasheet | None]]

    @property
    def units(self) -> tuple[str, ...]:
        """The units' run ids, in manifest order."""
        return tuple(run.id for run in self.runs)

    @property
    def missing(self) -> tuple[str, ...]:
        """Units without a metrics.json (their chapters failed or were not built)."""
        return tuple(u for u in self.units if not self.metrics[u].devices)

    @property
    def devices(self) -> tuple[str, ...]:
        """Every device any unit's metrics name, in order of first appearance."""
        seen: dict[str, None] = {}
        for unit in self.units:
            for device in self.metrics[unit].devices:
                seen.setdefault(device)
        return tuple(seen)


def find_lot(runs: list[Run], lot: str, *, source) -> tuple[str, list[Run]]:
    """The lot named ``lot`` (or whose folder is ``lot``), or the manifest's only lot when ``lot`` is empty."""
    grouped = lots(runs)
    if not grouped:
        raise ImucharError(f"{source}: no run names a lot; add lot = \"...\" to the static runs of one lot's units")
    if not lot and len(grouped) == 1:
        return next(iter(grouped.items()))
    for name, members in grouped.items():
        if lot in (name, lot_slug(name)):
            return name, members
    raise ImucharError(f"{source}: no lot called {lot!r}; the lots are {', '.join(repr(n) for n in grouped)}")


def _sheet(path: Path) -> Datasheet | None:
    try:
        return load_datasheet(path)
    except ImucharError:
        return None  # the unit's own chapters report a broken datasheet; here it counts as absent


def load_lot(manifest: str | Path, lot: str, report_dir: str | Path) -> Lot:
    """Read lot ``lot`` of ``manifest``: every unit's ``<report_dir>/<run id>/metrics.json`` and its datasheets."""
    name, members = find_lot(load_manifest(manifest), lot, source=manifest)
    metrics = {}
    for run in members:
        path = Path(report_dir) / run.id / "metrics.json"
        metrics[run.id] = read_metrics(path) if path.is_file() else RunMetrics.empty()
        if path.is_file() and metrics[run.id].run_id != run.id:  # a unit's file copied from another run is refused
            raise ImucharError(f"{path}: names run {metrics[run.id].run_id!r}, not the unit {run.id!r} (copied from "
                               "another run?); run make report again to merge it from the unit's own chapters")
    sheets = {run.id: {device: _sheet(path) for device, path in run.datasheets.items()} for run in members}
    return Lot(name, lot_slug(name), tuple(members), metrics, sheets)


def _entry(lot: Lot, unit: str, device: str, sensor: str, axis: str, key: str) -> float | Term | None:
    """A unit's term: a float (bias, std), a noise term (value, lower, upper, ...), or None."""
    measured = lot.metrics[unit].axis(device, sensor, axis)
    if measured is None:
        return None
    if key == BIAS_KEYS[sensor]:
        return measured.bias
    if key == STD_KEYS[sensor]:
        return measured.std
    return measured.term(key)


def _value(entry) -> float | None:
    if isinstance(entry, Term):
        entry = entry.value
    return None if entry is None or not math.isfinite(float(entry)) else float(entry)


def _datasheet_value(lot: Lot, unit: str, device: str, term: FleetTerm) -> float | None:
    sheet = lot.datasheets.get(unit, {}).get(device)
    return getattr(sheet, term.datasheet_field, None) if sheet is not None and term.datasheet_field else None


def analyse_lot(lot: Lot, *, coverage: float = 0.95, confidence: float = 0.90, alpha: float = 0.05) -> dict:
    """:func:`~imuchar_helpers.analysis.fleet.lot_term` of every (device, sensor, axis, term) the lot's units hold.

    ``alpha`` is the lot's false-alarm probability: the chance that a clean lot names any unit an outlier in any
    term. It is shared between the terms screened (Bonferroni), since a lot is judged on all of them at once.

    Returns
    -------
    dict
        ``{(device, sensor, axis, key): LotTerm}`` for every term some unit's metrics hold (resolved or not).
    """
    cells = []
    for device in lot.devices:
        for sensor, terms in FLEET_TERMS.items():
            for axis in AXES:
                for term in terms:
                    entries = [_entry(lot, u, device, sensor, axis, term.key) for u in lot.units]
                    if any(e is not None for e in entries):  # unresolved everywhere still shows, with its bounds
                        cells.append(((device, sensor, axis, term.key), term, [_value(e) for e in entries]))
    # A term resolved by fewer than half the built units is a selected subset: shown, but not screened or bounded.
    min_values = max(MIN_UNITS, math.ceil((len(lot.units) - len(lot.missing)) / 2))
    screened = sum(1 for *_, values in cells if sum(v is not None for v in values) >= min_values)
    per_term = alpha / max(screened, 1)
    return {where: lot_term(values, units=lot.units, scale=term.scale, coverage=coverage, confidence=confidence,
                            alpha=per_term, min_values=min_values)
            for where, term, values in cells}


def term_of(key: str) -> FleetTerm:
    """The :data:`FLEET_TERMS` entry whose key is ``key``."""
    return next(t for terms in FLEET_TERMS.values() for t in terms if t.key == key)


def _fmt(value: float | None) -> str:
    return NO_VALUE if value is None else f"{value:.4g}"


def _cell(entry) -> str:
    """A unit's term for a table: value [lower, upper], or "not resolved (< upper)"."""
    if entry is None:
        return NO_VALUE
    if not isinstance(entry, Term):
        return f"{float(entry):.5g}"
    if entry.value is None:
        upper = entry.upper
        return f"not resolved (< {upper:.3g})" if upper is not None else "not resolved"
    lower, upper = entry.lower, entry.upper
    bounds = f" [{lower:.3g}, {upper:.3g}]" if lower is not None and upper is not None else ""
    return f"{entry.value:.4g}{bounds}"


UNIT_COLUMNS = ("unit", "device", "sensor", "axis", "term", "value", "lower", "upper", "reason", "outlier",
                "outside_tolerance", "datasheet", "verdict")
LOT_COLUMNS = ("device", "sensor", "axis", "term", "label", "coverage", "confidence", "units", "median", "robust_sd",
               "robust_sd_pct", "scale", "k_factor", "interval_units", "tolerance_lower", "tolerance_upper", "outliers",
               "outside_tolerance", "datasheet", "upper_tolerance_vs_datasheet")


def unit_rows(lot: Lot, analysis: dict) -> pd.DataFrame:
    """The long table: one row per unit, device, sensor, axis and term, with bounds, flags and datasheet verdict."""
    rows = []
    for (device, sensor, axis, key), stats in analysis.items():
        term = term_of(key)
        for unit in lot.units:
            entry = _entry(lot, unit, device, sensor, axis, key)
            sheet = _datasheet_value(lot, unit, device, term)
            noise = entry if isinstance(entry, Term) else None
            rows.append({"unit": unit, "device": device, "sensor": sensor, "axis": axis, "term": key,
                         "value": _value(entry), "lower": noise.lower if noise else None,
                         "upper": noise.upper if noise else None,
                         "reason": noise.reason if noise else None,
                         "outlier": unit in stats.outliers, "outside_tolerance": unit in stats.outside,
                         "datasheet": sheet,
                         "verdict": verdict(noise.to_json(), sheet) if term.datasheet_field and noise else NO_VALUE})
    return pd.DataFrame(rows, columns=UNIT_COLUMNS)


def units_table(lot: Lot, analysis: dict, device: str, sensor: str, axis: str) -> pd.DataFrame:
    """Every unit's terms of one axis side by side (value [lower, upper]), outliers marked ⚑
    and units outside the interval ○.
    """
    rows = []
    for unit in lot.units:
        row = {"unit": unit}
        for term in FLEET_TERMS[sensor]:
            stats = analysis.get((device, sensor, axis, term.key))
            if stats is None:
                continue
            mark = " ⚑" if unit in stats.outliers else (" ○" if unit in stats.outside else "")
            row[term.label] = _cell(_entry(lot, unit, device, sensor, axis, term.key)) + mark
        rows.append(row)
    return pd.DataFrame(rows).set_index("unit")


def lot_rows(lot: Lot, analysis: dict) -> pd.DataFrame:
    """One row per device, sensor, axis and term: the lot's median and spread, tolerance interval, outliers,
    datasheet.
    """
    rows = []
    for (device, sensor, axis, key), stats in analysis.items():
        term = term_of(key)
        sheets = {_datasheet_value(lot, u, device, term) for u in lot.units} - {None}
        sheet = sheets.pop() if len(sheets) == 1 else None
        ti = stats.interval
        rows.append({"device": device, "sensor": sensor, "axis": axis, "term": key, "label": term.label,
                     "coverage": ti.coverage if ti else None, "confidence": ti.confidence if ti else None,
                     "units": stats.n_values, "median": stats.median, "robust_sd": stats.robust_sd,
                     "robust_sd_pct": None if stats.robust_sd_log is None else 100.0 * stats.robust_sd_log,
                     "scale": stats.scale, "k_factor": ti.k_factor if ti else None,
                     "interval_units": ti.n if ti else None,
                     "tolerance_lower": ti.lower if ti else None, "tolerance_upper": ti.upper if ti else None,
                     "outliers": " ".join(stats.outliers), "outside_tolerance": " ".join(stats.outside),
                     "datasheet": sheet,
                     "upper_tolerance_vs_datasheet": _tolerance_against(ti, sheet)})
    return pd.DataFrame(rows, columns=LOT_COLUMNS)


def _tolerance_against(ti, sheet: float | None) -> str:
    if ti is None or sheet is None:
        return NO_VALUE
    return "within datasheet" if ti.upper <= sheet else f"above datasheet ({ti.upper / sheet:.2f}×)"


def lot_table(rows: pd.DataFrame, device: str, sensor: str) -> pd.DataFrame:
    """The lot rows of one device and sensor, formatted for reading: median ± spread, interval, named units."""
    part = rows[(rows["device"] == device) & (rows["sensor"] == sensor)]
    levels = part.dropna(subset=["coverage"])
    level = f" ({levels['coverage'].iloc[0]:.0%}/{levels['confidence'].iloc[0]:.0%})" if len(levels) else ""
    table = pd.DataFrame({
        "axis": part["axis"], "term": part["label"], "units": part["units"],
        "median": [_fmt(v) for v in part["median"]],
        "robust spread": [f"{_fmt(sd)} ({pct:.1f} %)" if pct is not None and not pd.isna(pct) else _fmt(sd)
                          for sd, pct in zip(part["robust_sd"], part["robust_sd_pct"])],
        f"tolerance interval{level}": [NO_VALUE if pd.isna(lo) else f"[{lo:.4g}, {hi:.4g}] (k = {k:.3f}, n = {int(n)})"
                                          for lo, hi, k, n in zip(part["tolerance_lower"], part["tolerance_upper"],
                                                                  part["k_factor"], part["interval_units"])],
        "outliers": [v or NO_VALUE for v in part["outliers"]],
        "outside the interval": [v or NO_VALUE for v in part["outside_tolerance"]],
        "datasheet": [_fmt(None if pd.isna(v) else v) for v in part["datasheet"]],
        "upper limit vs datasheet": part["upper_tolerance_vs_datasheet"],
    })
    return table.set_index(["axis", "term"])


def unit_verdicts(lot: Lot, units: pd.DataFrame) -> pd.DataFrame:
    """Per unit: terms worse than, consistent with or better than the datasheet; outlier terms; the unit's verdict."""
    rows = []
    for unit in lot.units:
        mine = units[units["unit"] == unit]
        judged = mine[mine["verdict"].str.contains("datasheet", na=False) & ~mine["verdict"].eq("no datasheet value")]
        worse = judged[judged["verdict"].str.startswith("worse")]
        outlier = mine[mine["outlier"]]
        if unit in lot.missing:
            text = "not built"
        elif not len(judged):
            text = "no datasheet value to judge against"
        elif len(worse):
            text = "worse than datasheet"
        else:
            text = "meets datasheet"
        rows.append({"unit": unit, "terms judged": len(judged), "worse than datasheet": _where(worse),
                     "outlier in": _where(outlier), "verdict": text + (" (outlier)" if len(outlier) else "")})
    return pd.DataFrame(rows).set_index("unit")


def _where(rows: pd.DataFrame) -> str:
    """"ARW x, y, z; std x" from rows of the long table."""
    if rows.empty:
        return NO_VALUE
    parts = []
    for key, group in rows.groupby("term", sort=False):
        label = term_of(key).label.split(" [")[0]
        parts.append(f"{group['sensor'].iloc[0]} {label} {', '.join(group['axis'])}")
    return "; ".join(parts)


@dataclass(frozen=True)
class LotVerdict:
    """The lot's verdict: a short code and the sentence that explains it."""

    code: str
    sentence: str
    outliers: tuple[str, ...]
    worse: tuple[str, ...]


def lot_verdict(lot: Lot, units: pd.DataFrame, rows: pd.DataFrame) -> LotVerdict:
    """The lot in words, from the units' datasheet verdicts, the outlier screen and the tolerance limits.

    * ``fail``: a unit's whole confidence interval lies above its datasheet value on some term;
    * ``review``: no unit is worse than the datasheet, but the screen named outliers (listed);
    * ``not shown``: no unit fails and none is an outlier, but an upper tolerance limit lies above the datasheet,
      so the lot does not show that 95 % of its population meets the datasheet (at 90 % confidence);
    * ``pass``: none of these, and at least one term was judged against a datasheet;
    * ``homogeneous``: no datasheet to judge against, and no outlier among two or more units;
    * ``one unit``: only one unit is built and none is worse than its datasheet, so there is no spread to judge
      and no outlier screen (never "homogeneous", never "pass");
    * ``not built``: no unit has metrics yet.
    """
    built = [u for u in lot.units if u not in lot.missing]
    worse = tuple(dict.fromkeys(units.loc[units["verdict"].str.startswith("worse", na=False), "unit"]))
    flagged = list(units.loc[units["outlier"], "unit"])
    # most flagged first
    outliers = tuple(sorted(dict.fromkeys(flagged), key=lambda u: (-flagged.count(u), flagged.index(u))))
    judged = units["verdict"].str.contains("datasheet", na=False) & ~units["verdict"].eq("no datasheet value")
    above = rows[rows["upper_tolerance_vs_datasheet"].str.startswith("above", na=False)]
    head = f"Lot '{lot.name}': {len(built)} of {len(lot.units)} units built"
    parts = []
    if not built:
        code = "not built"
    elif worse:
        code = "fail"
        parts.append(f"{len(worse)} unit(s) worse than the datasheet: {', '.join(worse)}")
    elif len(built) < 2:
        code = "one unit"
    elif outliers:
        code = "review"
    elif len(above):
        code = "not shown"
    elif judged.any():
        code = "pass"
    else:
        code = "homogeneous"
    if len(built) < 2 and built:
        parts.append("a lot of one built unit has no spread and no outlier screen; build at least two units to judge "
                     "the lot")
    elif outliers:
        where = {u: _where(units[(units["unit"] == u) & units["outlier"]]) for u in outliers}
        parts.append("outlier(s) against the rest of the lot: " + "; ".join(f"{u} ({w})" for u, w in where.items()))
    else:
        parts.append("no unit stands out from the rest of the lot")
    if len(above):
        parts.append("upper tolerance limit above the datasheet for " + ", ".join(
            f"{r.sensor} {r.label.split(' [')[0]} {r.axis}" for r in above.itertuples()))
    elif judged.any() and not worse and len(built) >= 2:
        parts.append("every unit judged meets its datasheet and the upper tolerance limits lie within it")
    if lot.missing:
        parts.append(f"not built: {', '.join(lot.missing)}")
    return LotVerdict(code, f"{head}; verdict {code}: " + "; ".join(parts) + ".", outliers, worse)


def markdown_text(text: str) -> str:
    r"""User text (a lot's name, unit ids) safe inside Markdown: no emphasis, code, links, maths or HTML from it.

    Only the characters that start markup anywhere in a line are escaped (parentheses stay as they are, since
    ``\(`` opens inline maths in JupyterLab and nbconvert's MathJax); ``<``, ``>`` and ``&`` become entities.
    """
    import html
    import re

    return re.sub(r"([\\`*_\[\]$|~])", r"\\\1", html.escape(str(text), quote=False))


def verdict_markdown(verdict_: LotVerdict) -> str:
    """The verdict for the notebook: the code in bold, then the sentence."""
    return f"**Verdict: {verdict_.code}.** {markdown_text(verdict_.sentence)}"


def fleet_json(lot: Lot, analysis: dict, verdict_: LotVerdict, *, coverage: float, confidence: float,
               alpha: float) -> dict:
    """``fleet.json``: the lot, its units, every term's statistics and the verdict (plain JSON types).

    Its shape is ``imuchar_helpers/data/fleet.schema.json``, stamped with
    :data:`~imuchar_helpers.fleet_metrics.FLEET_FORMAT_VERSION`; :func:`write_fleet` writes it checked.
    """
    terms = {}
    for (device, sensor, axis, key), stats in analysis.items():
        ti = stats.interval
        terms.setdefault(device, {}).setdefault(sensor, {}).setdefault(axis, {})[key] = {
            "values": dict(zip(stats.units, stats.values)), "median": stats.median, "robust_sd": stats.robust_sd,
            "robust_sd_log": stats.robust_sd_log, "scale": stats.scale,
            "screen_threshold": stats.screen.threshold if stats.screen else None,
            "outliers": list(stats.outliers), "outside_tolerance": list(stats.outside),
            "tolerance_interval": None if ti is None else {"lower": ti.lower, "upper": ti.upper,
                                                           "k_factor": ti.k_factor,
                                                          "n": ti.n, "method": ti.method}}
    return {"format_version": FLEET_FORMAT_VERSION, "lot": lot.name, "slug": lot.slug, "units": list(lot.units),
            "missing": list(lot.missing),
            "coverage": coverage, "confidence": confidence, "alpha": alpha,
            "verdict": {"code": verdict_.code, "sentence": verdict_.sentence,
                        "outliers": list(verdict_.outliers), "worse_than_datasheet": list(verdict_.worse)},
            "devices": terms}


def fleet_outputs(out_dir: str | Path) -> ChapterOutputs:
    """The fleet chapter's outputs (its tables and ``fleet.json``) in the lot's folder ``out_dir``."""
    return ChapterOutputs(out_dir, FLEET_CHAPTER)


def write_fleet(out: ChapterOutputs, lot: Lot, analysis: dict, verdict_: LotVerdict, *, coverage: float,
                confidence: float, alpha: float) -> Path:
    """Write the lot's ``fleet.json`` (:func:`fleet_json`) into the chapter's folder, checked against its schema.

    Raises
    ------
    ImucharError
        One line naming the file and the key, when the document breaks the fleet contract (nothing is written).
    """
    document = fleet_json(lot, analysis, verdict_, coverage=coverage, confidence=confidence, alpha=alpha)
    return out.checked_json(FLEET_FILE, document, check=check_fleet_written)


def overview_markdown(lot: Lot) -> str:
    """The chapter's header: the lot, its units and what was found for each."""
    lines = [f"**Lot** {markdown_text(lot.name)} (report folder `lots/{lot.slug}`): {len(lot.units)} units, "
             f"{len(lot.units) - len(lot.missing)} with metrics; devices "
             f"{markdown_text(', '.join(lot.devices) or NO_VALUE)}."]
    if lot.missing:
        lines.append(f"\n> **Not built:** {markdown_text(', '.join(lot.missing))} (their chapters failed or have not "
                     "run; see the front page).")
    synthetic = [r.id for r in lot.runs if r.synthetic]
    if synthetic:
        lines.append(f"\n> **SYNTHETIC** units: {markdown_text(', '.join(synthetic))}.")
    return "\n".join(lines)


def figure_terms(analysis: dict, device: str, sensor: str) -> list[str]:
    """The terms of a device's sensor that some unit resolved, in table order (the ones worth a figure)."""
    held = {key for (d, s, _, key), stats in analysis.items() if d == device and s == sensor and stats.n_values}
    return [t.key for t in FLEET_TERMS[sensor] if t.key in held]


def term_figure(lot: Lot, analysis: dict, device: str, sensor: str, key: str):
    """The forest plot of one term (:func:`imuchar_helpers.plotting.fleet.plot_lot_term`),
    bounds and datasheet filled in.
    """
    from imuchar_helpers.plotting.fleet import plot_lot_term

    term = term_of(key)
    stats = {axis: analysis[(device, sensor, axis, key)] for axis in AXES if (device, sensor, axis, key) in analysis}
    bounds = {}
    for axis in stats:
        entries = [_entry(lot, u, device, sensor, axis, key) for u in lot.units]
        bounds[axis] = [(e.lower, e.upper) if isinstance(e, Term) else None for e in entries]
    sheets = {_datasheet_value(lot, u, device, term) for u in lot.units} - {None}
    return plot_lot_term(stats, bounds, label=term.label, datasheet=sheets.pop() if len(sheets) == 1 else None,
                         title=f"{device} {sensor} {term.label.split(' [')[0]} across lot {lot.name}")
