"""The build's side of the fleet chapter: one make target per lot, its execution, and its place on the front page.

A lot's chapter is ``OUT/lots/<slug>/06_fleet.html`` (``slug`` from
:func:`imuchar_helpers.io.manifest.lot_slug`: ASCII letters, digits and
dashes only). In the plan it is ``done/lots/<slug>/06_fleet.ok``, after the
``done/<run>/metrics.ok`` of every run of the lot and the lot's input digest
``inputs/lots/<slug>/06_fleet.sha256`` (its name, its runs, their datasheets,
the notebook and the helpers). The lot's name is user text, so it never reaches
the makefile or a shell: the recipe passes only the slug, and the chapter reads
the name from the manifest.
"""

from __future__ import annotations

import hashlib
import html
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.fleet_metrics import StaleFleetError, read_fleet
from imuchar_helpers.io.manifest import LOTS_FOLDER, Run, load_manifest, lot_slug, lots
from imuchar_helpers.io.outputs import canonical_json
from imuchar_helpers.pipeline.execute import execute_notebook, run_recorded
from imuchar_helpers.pipeline.paths import NOTEBOOKS, display_path, inputs_stamp, write_text_if_changed
from imuchar_helpers.pipeline.records import read_status

FLEET_CHAPTER = "06_fleet"
FLEET_TITLE = "6. Fleet"


def lot_dir(out_root: Path, name: str) -> Path:
    """The lot's report folder: ``OUT/lots/<slug>``."""
    return Path(out_root) / LOTS_FOLDER / lot_slug(name)


def lot_rules(runs: list[Run], out_root: Path, digests, helpers: str) -> tuple[list[str], list[str]]:
    """Plan lines and targets (relative to OUT/.build) for every lot: its fleet chapter after its runs' merges."""
    lines, targets = [], []
    for name, members in lots(runs).items():
        key = f"{LOTS_FOLDER}/{lot_slug(name)}"
        parts = {"lot": name, "runs": [run.id for run in members], "helpers": helpers,
                 "notebook": digests.of(NOTEBOOKS / f"{FLEET_CHAPTER}.ipynb"),
                 "datasheets": sorted({digests.of(p) for run in members for p in run.datasheets.values()})}
        write_text_if_changed(inputs_stamp(out_root, key, FLEET_CHAPTER),
                              hashlib.sha256(canonical_json(parts).encode()).hexdigest() + "\n")
        target = f"done/{key}/{FLEET_CHAPTER}.ok"
        lines += [f"{target}: inputs/{key}/{FLEET_CHAPTER}.sha256 "
                  f"{' '.join(f'done/{run.id}/metrics.ok' for run in members)}",
                  f"\t@$(PYTHON) -m imuchar_helpers.pipeline fleet --context context.json --lot {lot_slug(name)}"]
        targets.append(target)
    return lines, targets


def run_fleet(runs_path: Path, out_root: Path, slug: str) -> bool:
    """Execute and render the fleet chapter of the lot whose folder is ``slug``; True on success (failures recorded)."""
    def work() -> None:
        names = [name for name in lots(load_manifest(runs_path)) if lot_slug(name) == slug]
        if not names:
            raise ImucharError(f"{runs_path}: no lot has the folder {LOTS_FOLDER}/{slug} any more; run make report "
                               "again")
        name = names[0]
        execute_notebook(FLEET_CHAPTER, lot_dir(out_root, name),
                         {"manifest": display_path(runs_path), "lot": name, "report_dir": display_path(out_root)},
                         label=f"lot {slug}")

    return run_recorded(out_root, f"{LOTS_FOLDER}/{slug}", FLEET_CHAPTER, work)


def lots_section(runs: list[Run], out_root: Path) -> str:
    """The front page's "Lots" section: per lot its units, the fleet chapter's link and status, and the lot verdict."""
    grouped = lots(runs)
    if not grouped:
        return ""
    rows = []
    for name, members in grouped.items():
        folder = lot_dir(out_root, name)
        href = f"{LOTS_FOLDER}/{lot_slug(name)}"
        status = read_status(folder, FLEET_CHAPTER)
        fleet = folder / "fleet.json"
        verdict = _verdict(fleet) if status["status"] == "ok" else ("—", "")
        if status["status"] == "ok":
            chapter = (f'<a href="{href}/{FLEET_CHAPTER}.html">{FLEET_TITLE}</a> <span class="ok">✔</span>'
                       f' · <a href="{href}/fleet.json">fleet.json</a>')
        elif status["status"] == "failed":
            chapter = (f'{FLEET_TITLE} <span class="failed">✘ failed</span>'
                       f'<div class="reason">{html.escape(status["message"])}</div>')
        else:
            chapter = f'{FLEET_TITLE} <span class="notbuilt">(not built)</span>'
        code, sentence = verdict
        rows.append(f"<tr><td><b>{html.escape(name)}</b></td><td>{len(members)}</td><td>{chapter}</td>"
                    f"<td><b>{html.escape(code)}</b><br>{html.escape(sentence)}</td></tr>")
    return ("<h2 id=\"lots\">Lots</h2>\n<p>Runs that name the same <code>lot</code> are the units of one lot; its "
            "fleet chapter compares them (every unit's terms, the lot's median and spread, a normal tolerance "
            "interval, outliers, datasheet "
            "verdicts).</p>\n<table><tr><th>lot</th><th>units</th><th>chapter</th><th>verdict</th></tr>"
            + "".join(rows) + "</table>")


def _verdict(fleet: Path) -> tuple[str, str]:
    """(code, sentence): the lot's verdict from its fleet.json (:func:`imuchar_helpers.fleet_metrics.read_fleet`).

    A file of an older format is "stale", a damaged one an "error", each with its one line: never a stop of
    the front page.
    """
    if not fleet.is_file():
        return "—", ""
    try:
        verdict = read_fleet(fleet).verdict
    except StaleFleetError as exc:
        return "stale", str(exc)
    except ImucharError as exc:
        return "error", str(exc)
    return verdict.code, verdict.sentence


def lot_summary(runs: list[Run], out_root: Path) -> tuple[str, int]:
    """(", N lot(s) built, M failed" for the build's last line, or "" without lots; the number failed)."""
    grouped = lots(runs)
    if not grouped:
        return "", 0
    states = [read_status(lot_dir(out_root, name), FLEET_CHAPTER)["status"] for name in grouped]
    failed = states.count("failed")
    return f", {states.count('ok')} lot(s) built, {failed} failed", failed


def lot_pages(runs: list[Run], out_root: Path) -> list[tuple[str, Path]]:
    """(lot name, its built 06_fleet.html) for every lot whose fleet chapter succeeded, for the printed companion."""
    pages = []
    for name in lots(runs):
        page = lot_dir(out_root, name) / f"{FLEET_CHAPTER}.html"
        if read_status(lot_dir(out_root, name), FLEET_CHAPTER)["status"] == "ok" and page.is_file():
            pages.append((name, page))
    return pages
