"""The thesis's section of the front page: every published number beside its recomputation, and the errata.

The front page (:mod:`imuchar_helpers.pipeline.report`) asks for it through :mod:`imuchar_helpers.plugins` with the
runs that set ``thesis = true`` and its reader of a run's checked metrics.
"""

from __future__ import annotations

import html
from collections.abc import Callable, Sequence

import pandas as pd

from imuchar_helpers.metrics import RunMetrics
from imuchar_helpers.plugins import FrontPageSection
from imuchar_helpers.thesis.errata import ERRATA, arw_note, table4_header_note
from imuchar_helpers.thesis.published import DEVICES, published, replica_white_arw_deg_rt_hr
from imuchar_helpers.units import AXES

#: The front page's opening sentence when a run of the manifest is the thesis's.
FRONT_PAGE_INTRO = ("A reproducible companion to K. H. Young (2015), <i>Characterization Tests of IMUs for Small "
                    "Satellite Implementation</i>, and the same analysis for any IMU.")


def _table1_rows(add, pub: dict, static: RunMetrics, device: str) -> None:
    for sensor, unit in (("gyro", "deg/s"), ("accel", "m/s²")):
        for i, axis in enumerate(AXES):
            got = static.axis(device, sensor, axis)
            for stat in ("mean", "std"):
                ours = None if got is None else got.bias if stat == "mean" else got.std
                add("Table 1", f"{sensor} {stat}", device, axis, pub["table1"][device][sensor][stat][i], ours, unit,
                    "replica calibrated to this table")


def _arw_note(device: str, axis: str, got) -> str:
    note = arw_note(device, axis, "front_page")
    own = replica_white_arw_deg_rt_hr().get(device)
    value = (got.term("arw_deg_rt_hr").value if got and got.term("arw_deg_rt_hr") else None)
    if own is not None and value is not None:
        agree = "is" if abs(value / own - 1) < 0.05 else "is not"
        note += (f"; the replica's own white noise is {own:g} deg/√h and the selected model {agree} within 5 % of it "
                 f"(its white angle noise is a separate −1 term)")
    return note


def _table2_rows(add, pub: dict, static: RunMetrics, device: str) -> None:
    for i, axis in enumerate(AXES):
        got = static.axis(device, "gyro", axis)
        for key, label in (("arw_deg_rt_hr", "ARW"), ("bias_instability_deg_hr", "bias instability")):
            note = _arw_note(device, axis, got) if key == "arw_deg_rt_hr" else ""
            term = got.term(key) if got else None
            add("Table 2", label, device, axis, pub["table2"][device][key][i], term.value if term else None,
                "deg/√h" if key == "arw_deg_rt_hr" else "deg/h", note)


def _vibration_rows(add, pub: dict, by_kind: dict) -> None:
    for table, kind in (("Table 3", "sine"), ("Table 4", "random")):
        vib = by_kind.get(kind, RunMetrics.empty())
        levels = pub["table3" if kind == "sine" else "table4"]["levels"]
        for device in DEVICES:
            for stat in ("std", "mean"):
                values = pub["table3" if kind == "sine" else "table4"][device][stat]
                for i, axis in enumerate(AXES):
                    for j, level in enumerate(levels):
                        found = vib.vibration_stat(level, device, "gyro", axis)
                        ours = getattr(found, stat) if found else None
                        add(table, f"gyro {stat}, {level}", device, axis, values[i][j], ours, "deg/s",
                            table4_header_note(kind, stat, j))


def comparison_table(runs: Sequence, metrics_of: Callable[..., RunMetrics]) -> pd.DataFrame:
    """Every published number of Tables 1–4 beside this project's recomputation on the replica runs.

    Parameters
    ----------
    runs : sequence of Run
        The thesis's runs (one per kind: static, sine, random).
    metrics_of : callable
        A run's checked metrics (empty when not built).
    """
    pub = published()
    rows = []

    def add(table, quantity, device, axis, thesis_value, ours, unit, note=""):
        rows.append({"table": table, "quantity": quantity, "device": device, "axis": axis, "unit": unit,
                     "thesis": thesis_value, "this project": ours, "note": note})

    by_kind = {run.kind: metrics_of(run) for run in runs}
    static = by_kind.get("static", RunMetrics.empty())
    for device in DEVICES:  # per device: its Table 1 rows, then its Table 2 rows
        _table1_rows(add, pub, static, device)
        _table2_rows(add, pub, static, device)
    _vibration_rows(add, pub, by_kind)
    frame = pd.DataFrame(rows)
    if not frame.empty:
        frame["ratio"] = [o / t if isinstance(o, (int, float)) and t else None for o, t in zip(frame["this project"],
                                                                                               frame["thesis"])]
    return frame


def front_page_section(runs: Sequence, metrics_of: Callable[..., RunMetrics]) -> FrontPageSection:
    """The section: a paragraph, the table of :func:`comparison_table` (folded), and the errata as a list."""
    rows = comparison_table(runs, metrics_of)
    errata = "".join(f"<li><b>{html.escape(k)}.</b> {html.escape(v)}</li>" for k, v in ERRATA)
    before = f"""<h2 id="thesis">The thesis and this project</h2>
<p>Every number of the thesis's Tables 1–4 beside its recomputation on the replica runs. The replica is SYNTHETIC and
calibrated to Tables 1, 3 and 4, so agreement there checks the pipeline; Table 2 is recomputed from the \
replica's noise.</p>
<details><summary>{len(rows)} published numbers (click to open)</summary>"""
    after = f"""</details>
<h3>What the thesis got wrong, and what this project does instead</h3><ul>{errata}</ul>"""
    return FrontPageSection(before=before, table=rows, after=after)
