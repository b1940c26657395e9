"""Report assembly: a run's merged metrics.json, its provenance, and the front page.

Layout of a report folder::

    reports/
      index.html                    links every chapter of every run, with status
      <run id>/
        01_static_bias.ipynb/.html  the executed notebook and its rendering
        metrics.json                merged over the chapters that ran
        metrics/<chapter>.json      what each chapter wrote
        status/<chapter>.json       ok or failed, with the one-line reason
        tables/<chapter>_<name>.csv
"""

from __future__ import annotations

import html
import json
import platform
import re
import shutil
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import Run
from imuchar_helpers.io.outputs import atomic_write_text, deep_merge, sha256_file, write_json
from imuchar_helpers.metrics import FORMAT_VERSION, check_written, read_metrics
from imuchar_helpers.pipeline.dashboard import (
    LINE_BREAK,
    checked_metrics,
    dashboard,
    device_comparison,
    load_metrics,
    model_fit_summary,
)
from imuchar_helpers.pipeline.fleet import lot_pages, lots_section
from imuchar_helpers.pipeline.paths import PROJECT_ROOT, display_path
from imuchar_helpers.pipeline.records import read_status, stale_page
from imuchar_helpers.plugins import front_page_intro, front_page_sections

PROVENANCE_PACKAGES = ("numpy", "scipy", "pandas", "matplotlib", "AllanTools", "papermill", "nbconvert", "pyarrow")
CHAPTER_TITLES = {
    "01_static_bias": "1. Static bias and standard deviation",
    "02_allan_variance": "2. Allan variance and noise terms",
    "03_sine_sweep": "3. Sine sweep",
    "04_random_vibration": "4. Random vibration",
    "05_gyro_model": "5. Gyro model",
}


def git_commit(root: Path = PROJECT_ROOT) -> str:
    """The project's commit, with "+dirty" when tracked files differ from it; "unknown" outside git."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True,
                               text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def provenance() -> dict:
    """What produced a report: the project's commit and the versions of the packages that computed it."""
    versions = {}
    for name in PROVENANCE_PACKAGES:
        try:
            versions[name.lower()] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name.lower()] = None
    return {"git_commit": git_commit(), "python": platform.python_version(), "packages": versions}


def merge_metrics(run: Run, run_dir: Path, *, current_sha256: str | None = None) -> dict:
    """Merge the chapters' metrics of ``run`` with its identity and provenance into ``metrics.json``.

    Only chapters whose status is ok contribute (a failed chapter's numbers are withdrawn). With
    ``current_sha256`` (the digest of the run's input as it is now), a chapter that analysed other bytes
    is left out too and listed as ``"stale"`` under ``chapters``: a run's numbers come from one input.
    A chapter file that is not valid JSON or breaks the metrics contract is left out the same way.
    """
    current = current_sha256 if current_sha256 and re.fullmatch(r"[0-9a-f]{64}", current_sha256) else None
    merged: dict = {
        "format_version": FORMAT_VERSION,
        "run_id": run.id,
        "title": run.title,
        "kind": run.kind,
        "synthetic": run.synthetic,
        "source": {
            "path": display_path(run.csv),
            "sha256": None,
            "layout": display_path(run.layout),
            "layout_sha256": sha256_file(run.layout) if run.layout.is_file() else None,
        },
        "chapters": {chapter: read_status(run_dir, chapter)["status"] for chapter in run.chapters},
        "provenance": provenance(),
    }
    analysed = {}
    for chapter in run.chapters:
        path = run_dir / "metrics" / f"{chapter}.json"
        if merged["chapters"][chapter] != "ok" or not path.is_file():
            continue
        try:
            digest = read_metrics(path, partial=True).source_sha256  # the contract, NaN included
            metrics = json.loads(path.read_text())
        except Exception:  # noqa: BLE001 - a damaged chapter file is rebuilt, never merged
            merged["chapters"][chapter] = "stale"
            continue
        if current is not None and digest is not None and digest != current:
            merged["chapters"][chapter] = "stale"
            continue
        analysed[chapter] = digest
        deep_merge(merged, metrics)
    merged["run_id"] = run.id  # a chapter's file never renames the run
    # The sha256 is of the bytes the chapters analysed; chapters that read different bytes are listed, never hidden.
    digests = {d for d in analysed.values() if d}
    merged["source"]["sha256"] = digests.pop() if len(digests) == 1 else None
    if len(set(analysed.values())) > 1:
        merged["source"]["sha256_by_chapter"] = analysed
    write_json(run_dir / "metrics.json", merged, check=check_written)
    return merged


_INDEX_CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 2em auto; \
max-width: 1100px; color: #222; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
table { border-collapse: collapse; width: 100%; margin: 1em 0; font-size: 14px; }
th, td { border: 1px solid #ccc; padding: 6px 8px; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
.ok { color: #1a7f37; } .failed { color: #b00020; font-weight: bold; } .notbuilt { color: #888; }
.tag { display: inline-block; padding: 0 6px; border-radius: 3px; font-size: 11px; background: #eee; margin-left: 4px; }
.synthetic { background: #ffe1a8; } .real { background: #c8f0c8; }
.reason { color: #b00020; font-size: 12px; }
footer { color: #666; font-size: 12px; margin-top: 2em; }
table.data { font-size: 12px; } table.data td { white-space: normal; }
td code { overflow-wrap: anywhere; }  /* a long recording path wraps instead of pushing the table past the page */
h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
"""


def write_index(runs: list[Run], out_root: Path) -> Path:
    """Write ``index.html``: every chapter of every run with its status, linked; failed runs with their reason."""
    rows = [_run_row(run, out_root) for run in runs]
    prov = provenance()
    packages = ", ".join(f"{k} {v}" for k, v in prov["packages"].items() if v)
    board = _guarded(lambda: _frame_html(dashboard(runs, out_root), "No static run has been built yet."), "dashboard")
    fit_lines = _guarded(lambda: model_fit_summary(runs, out_root), "", [])
    board += f"<ul>{''.join(f'<li>{html.escape(line)}</li>' for line in fit_lines)}</ul>" if fit_lines else ""
    devices = _guarded(lambda: _frame_html(device_comparison(runs, out_root), "No run has been built yet."),
                       "device table")
    # A plug-in's section (a published reference some run of the manifest turns on), through the one hook.
    sections = _guarded(lambda: front_page_sections(runs, lambda run: load_metrics(out_root, run)), "", [])
    plugin_html = "".join(section.before + _frame_html(section.table, "") + section.after for section in sections)
    # A reference is named only where a run of the manifest is compared with it; a user's own report speaks of its
    # devices.
    intro = front_page_intro(runs) or (
        f"The characterization of {len(runs)} recorded run(s): "
        f"{html.escape(', '.join(sorted({run.id for run in runs})))}.")
    synthetic_note = (" Runs marked SYNTHETIC are the project's seeded replica recordings, not measurements."
                      if any(run.synthetic for run in runs) else "")
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>imuchar report</title><style>{_INDEX_CSS}</style></head>
<body>
<h1>imuchar: IMU characterization report</h1>
<p>{intro}
Each chapter is an executed notebook; its tables are in <code>tables/</code> and its numbers in \
<code>metrics.json</code>.{synthetic_note}</p>
<h2 id="dashboard">Dashboard</h2>
<p>Per device, sensor and axis of each static run: bias and std, the Allan noise terms of the selected noise model (with
their confidence bounds) against the datasheet, whether that model fits the measured curve, and the vibration \
sensitivity of the same device. A verdict compares the whole confidence
interval with the datasheet value.</p>
{board}
<h2 id="devices">The devices side by side</h2>
{devices}
{plugin_html}
{_guarded(lambda: lots_section(runs, out_root), "lots table")}
<h2 id="chapters">Chapters</h2>
<table><tr><th>run</th><th>kind</th><th>data</th><th>chapters</th><th>metrics</th></tr>
{''.join(rows)}
</table>
<footer>Built from commit <code>{html.escape(prov['git_commit'])}</code> with Python \
{html.escape(prov['python'])}; {html.escape(packages)}.</footer>
</body></html>
"""
    return write_if_changed(out_root / "index.html", page)


def _run_row(run: Run, out_root: Path) -> str:
    """One run's row of the chapters table: the run, its kind and data, each chapter's cell, its metrics.json."""
    run_dir = out_root / run.id
    tag = '<span class="tag synthetic">SYNTHETIC</span>' if run.synthetic else '<span class="tag real">real data</span>'
    metrics, problem = checked_metrics(out_root, run)
    cells = [_chapter_cell(run, run_dir, chapter, metrics) for chapter in run.chapters]
    metrics_link = _metrics_cell(run, run_dir, problem)
    return (
        f"<tr><td><b>{html.escape(run.id)}</b>{tag}<br>{html.escape(run.title)}</td><td>{html.escape(run.kind)}</td>"
        f"<td><code>{html.escape(display_path(run.csv))}</code></td><td>{'<br>'.join(cells)}</td>"
        f"<td>{metrics_link}</td></tr>"
    )


def _chapter_cell(run: Run, run_dir: Path, chapter: str, metrics) -> str:
    """A chapter's link and status (ok, stale, failed with its reason and withdrawn page, not built)."""
    status = read_status(run_dir, chapter)
    title = html.escape(CHAPTER_TITLES.get(chapter, chapter))
    if status["status"] == "ok" and metrics.chapter_status(chapter) == "stale":
        return (f'<s><a href="{html.escape(run.id)}/{chapter}.html">{title}</a></s> <span class="failed">stale</span>'
                '<div class="reason">built from another version of the input; left out of metrics.json '
                'and built again by the next make report</div>')
    if status["status"] == "ok":
        return f'<a href="{html.escape(run.id)}/{chapter}.html">{title}</a> <span class="ok">✔</span>'
    if status["status"] == "stale":
        old = stale_page(run_dir, chapter)
        withdrawn = (f' · <s><a href="{html.escape(run.id)}/stale/{chapter}/{chapter}.html">last page</a></s>'
                     if old else "")
        return (f'{title} <span class="failed">stale</span>{withdrawn}'
                f'<div class="reason">{html.escape(status["message"])}</div>')
    if status["status"] == "failed":
        failed = (run_dir / f"{chapter}.failed.ipynb").is_file()
        link = f'<a href="{html.escape(run.id)}/{chapter}.failed.ipynb">{title}</a>' if failed else title
        old = stale_page(run_dir, chapter)
        withdrawn = (f' · <s><a href="{html.escape(run.id)}/stale/{chapter}/{chapter}.html">last good page</a></s> '
                     '(stale: withdrawn, its numbers are not on this page)') if old else ""
        return (f'{link} <span class="failed">✘ failed</span>{withdrawn}'
                f'<div class="reason">{html.escape(status["message"])}</div>')
    return f'{title} <span class="notbuilt">(not built)</span>'


def _metrics_cell(run: Run, run_dir: Path, problem: str | None) -> str:
    """The run's metrics.json link (and exports/), or why it is not shown, not merged or inconsistent."""
    merge_status = read_status(run_dir, "metrics")
    if problem is not None:
        return f'<span class="failed">✘ metrics.json not shown</span><div class="reason">{html.escape(problem)}</div>'
    if merge_status["status"] in ("failed", "stale"):
        state = "not merged" if merge_status["status"] == "failed" else "inconsistent"
        return (f'<span class="failed">✘ metrics.json {state}'
                f'</span><div class="reason">{html.escape(merge_status["message"])}</div>')
    merged = (run_dir / "metrics.json").is_file()
    metrics_link = f'<a href="{html.escape(run.id)}/metrics.json">metrics.json</a>' if merged else ""
    if metrics_link and (run_dir / "exports").is_dir():  # the filters' files: Kalibr, VINS, ORB-SLAM3, PX4, ...
        metrics_link += f'<br><a href="{html.escape(run.id)}/exports/">exports/</a>'
    return metrics_link


def write_if_changed(path: Path, text: str) -> Path:
    """Write ``text`` atomically unless ``path`` already holds exactly these bytes (a no-op build rewrites nothing)."""
    data = text.encode("utf-8")
    try:
        if path.stat().st_size == len(data) and path.read_bytes() == data:
            return path
    except OSError:
        pass
    return atomic_write_text(path, text)


def _guarded(make, what: str, fallback=None):
    """A section of the front page, or one line saying why it could not be made: the page is always written."""
    try:
        return make()
    except Exception as exc:  # noqa: BLE001 - one table's fault never stops the front page
        if fallback is not None or not what:
            return fallback
        return (f'<p class="reason">The {html.escape(what)} could not be made ({html.escape(type(exc).__name__)}: '
                f'{html.escape(str(exc))}); the chapters below are unaffected.</p>')


def _frame_html(frame, empty: str) -> str:
    if frame is None or frame.empty:
        return f"<p><i>{html.escape(empty)}</i></p>"
    body = frame.to_html(index=False, na_rep="—", float_format=lambda v: f"{v:.5g}", border=0, classes="data")
    return body.replace(LINE_BREAK, "<br>")


_PRINT_CSS = """
@page { size: A4; margin: 14mm 12mm; }
body { max-width: none; margin: 0; }
section.chapter { break-before: page; }
h1, h2, h3 { break-after: avoid; }
.jp-MarkdownCell { break-after: avoid; }
.jp-OutputArea-output img, .jp-RenderedImage, table { break-inside: avoid; }
img { max-width: 100%; height: auto; }
details.imuchar-code, .jp-CodeCell .jp-Cell-inputWrapper, .jp-InputPrompt { display: none !important; }
"""


def _chapter_body(page: str) -> tuple[str, str]:
    """(the chapter's <style> blocks, the content of its <main>) from an nbconvert page."""
    styles = "".join(re.findall(r"<style[^>]*>.*?</style>", page, flags=re.S))
    match = re.search(r"<main>(.*)</main>", page, flags=re.S)
    return styles, match.group(1) if match else page


def write_companion(runs: list[Run], out_root: Path) -> Path:
    """One HTML document for printing: the front page, then every built chapter of every run in chapter order."""
    front = ((out_root / "index.html").read_text() if (out_root / "index.html").is_file()
             else write_index(runs, out_root).read_text())
    front_body = front.split("<body>", 1)[1].rsplit("</body>", 1)[0]
    styles, sections = "", []
    for run in runs:
        for chapter in run.chapters:
            path = out_root / run.id / f"{chapter}.html"
            if read_status(out_root / run.id, chapter)["status"] != "ok" or not path.is_file():
                continue
            chapter_styles, body = _chapter_body(path.read_text())
            styles = styles or chapter_styles  # every chapter carries the same JupyterLab stylesheet
            sections.append(f'<section class="chapter"><p class="runline">Run <b>{html.escape(run.id)}</b>: '
                            f'{html.escape(run.title)}</p>{body}</section>')
    for name, path in lot_pages(runs, out_root):
        chapter_styles, body = _chapter_body(path.read_text())
        styles = styles or chapter_styles
        sections.append('<section class="chapter"><p class="runline">Lot '
                        f'<b>{html.escape(name)}</b></p>{body}</section>')
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>imuchar companion</title>{styles}'
            f"<style>{_INDEX_CSS}{_PRINT_CSS}</style></head><body class=\"jp-Notebook\">"
            f"<section class=\"front\">{front_body}</section>{''.join(sections)}</body></html>")
    return atomic_write_text(out_root / "companion.html", page)


def chromium_binary() -> str | None:
    """The path of the first Chromium or Chrome on PATH, or None."""
    return next((found for name in ("chromium", "chromium-browser", "google-chrome") if (found := shutil.which(name))),
                None)


def print_pdf(html_path: Path, pdf_path: Path) -> Path:
    """Print ``html_path`` to ``pdf_path`` with headless Chromium (no network, no header or footer)."""
    browser = chromium_binary()
    if browser is None:
        raise ImucharError("make pdf needs a headless browser: install Debian's chromium (apt-get install chromium) "
                           "and run it again")
    tmp = pdf_path.with_name(pdf_path.name + ".tmp")
    with tempfile.TemporaryDirectory() as profile:
        command = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                   "--disable-background-networking", "--disable-component-update", "--disable-sync",
                   f"--user-data-dir={profile}", "--no-pdf-header-footer", "--run-all-compositor-stages-before-draw",
                   f"--print-to-pdf={tmp}", html_path.resolve().as_uri()]
        result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    if result.returncode != 0 or not tmp.is_file() or tmp.stat().st_size == 0:
        raise ImucharError(f"chromium could not print {html_path} (exit {result.returncode}); "
                           "run it by hand to see why")
    tmp.replace(pdf_path)
    return pdf_path
