"""Device-neutral chapters: a run that is not the thesis's reads nothing of the thesis.

The thesis's prose, tables and figures appear only for runs with ``thesis = true``
(one guard, ``ChapterContext.plugin_part("thesis", key)``). These tests render
non-thesis runs through the chapters and fail on the thesis's phrases; the model
and vibration notebook tests (test_model_chapter.py, test_vibration_chapters.py)
use :func:`thesis_phrases` on their own non-thesis fixtures.
"""

from __future__ import annotations

import json
import re
import textwrap

import nbformat
import pandas as pd
import pytest
from IPython.display import Markdown

from imuchar_helpers.chapters.context import ChapterContext, open_chapter
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.thesis.notes import NOTES

#: What only the thesis's part of a chapter may say.
THESIS_PHRASES = re.compile(
    r"(?i:\bthesis\b|thesis's)|Epson|SBG|Ellipse|[Tt]estbed|20 Hz polling|Simulink (?:study|run)|Young \(?2015|"
    r"\bTables? [1-4]\b|\bFigs?\. \d"
)


def visible_text(notebook) -> str:
    """What a reader of the executed notebook sees: its Markdown cells and every output (not the folded code)."""
    nb = nbformat.read(notebook, as_version=4)
    parts = []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            parts.append(cell.source)
        for output in cell.get("outputs", []):
            parts.append(output.get("text", ""))
            data = output.get("data", {})
            parts += [data[key] for key in ("text/markdown", "text/plain", "text/html") if key in data]
    return "\n".join(parts)


def thesis_phrases(notebook) -> list[str]:
    """Every thesis phrase in what a reader sees, each with some context (empty when there is none)."""
    text = visible_text(notebook)
    return [text[max(0, m.start() - 60): m.end() + 40].replace("\n", " ") for m in THESIS_PHRASES.finditer(text)]


def test_the_phrase_check_finds_the_thesis_in_the_thesis_notes():
    # the check can fail: every chapter's thesis text trips it
    for chapter, notes in NOTES.items():
        for key, text in notes.items():
            assert THESIS_PHRASES.search(text), (chapter, key)


@pytest.mark.notebook
def test_the_static_chapter_of_a_real_phone_record_has_no_thesis_text(phone_chapters):
    folder = phone_chapters("01_static_bias")  # the session's one execution of the phone run's chapter 1
    found = thesis_phrases(folder / "01_static_bias.ipynb")
    assert not found, found
    page = (folder / "01_static_bias.html").read_text()
    assert "Epson" not in page and "testbed" not in page.lower() and "Table 1" not in page
    metrics = json.loads((folder / "metrics" / "01_static_bias.json").read_text())
    # the signed reading of the axis that carries gravity, as the metrics hold it
    z = metrics["devices"]["phone"]["accel"]["z"]["bias_m_s2"]
    assert f"the z axis carries gravity and reads {z:+.4f} m/s²" in visible_text(folder / "01_static_bias.ipynb")


def _context(tmp_path, simple_run, *, thesis_run: bool, description: str | None = "a bench IMU") -> ChapterContext:
    csv, layout, _ = simple_run
    if description is not None:
        described = tmp_path / f"described_{thesis_run}.toml"
        described.write_text(layout.read_text().replace('name = "simple"', 'name = "simple"\ndescription = '
                                                                           f'"{description}"'))
        layout = described
    manifest = tmp_path / f"runs_{thesis_run}.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "r"
        csv = "{csv.as_posix()}"
        layout = "{layout.as_posix()}"
        kind = "static"
        synthetic = true
        thesis = {"true" if thesis_run else "false"}
    """))
    return open_chapter(manifest, "r", tmp_path / "out", "01_static_bias")


def test_the_banner_names_the_layout_without_empty_brackets_and_the_sensors(tmp_path, simple_run):
    ctx = _context(tmp_path, simple_run, thesis_run=False, description=None)
    banner = ctx.banner().data
    assert "layout simple  " in banner and "()" not in banner
    assert "imu: gyro (x, y, z), accelerometer (x, y, z)" in banner
    assert "SYNTHETIC" in banner and not THESIS_PHRASES.search(banner)


def test_the_banner_gives_the_layout_description_and_the_thesis_note_only_on_a_thesis_run(tmp_path, simple_run):
    ctx = _context(tmp_path, simple_run, thesis_run=True)
    banner = ctx.banner().data
    assert "layout simple (a bench IMU)" in banner and "thesis" in banner


def test_plugin_part_is_the_one_guard(tmp_path, simple_run, monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    ctx = _context(tmp_path, simple_run, thesis_run=False)
    assert ctx.plugin_part("thesis", "table1") is False and shown == []
    ctx = _context(tmp_path, simple_run, thesis_run=True)
    assert ctx.plugin_part("thesis", "table1") is True
    assert len(shown) == 1 and isinstance(shown[0], Markdown) and "Table 1" in shown[0].data
    assert ctx.plugin_part("thesis", "no such note") is True and len(shown) == 1, "a key without text shows nothing"
    with pytest.raises(ImucharError, match="no plug-in named 'thesys'"):
        ctx.plugin_part("thesys", "table1")


def test_show_table_saves_and_displays_formatted(tmp_path, simple_run, monkeypatch):
    shown = []
    monkeypatch.setattr("IPython.display.display", lambda obj: shown.append(obj))
    ctx = _context(tmp_path, simple_run, thesis_run=False)
    frame = pd.DataFrame({"a": [1.23456, float("nan")]})
    ctx.show_table("demo", frame, "{:.2f}")
    assert (tmp_path / "out" / "tables" / "01_static_bias_demo.csv").read_text().splitlines()[1] == "0,1.23456"
    html = shown[0].to_html()
    assert "1.23" in html and "1.2346" not in html and "–" in html
    ctx.show_table("plain", frame)
    assert shown[1] is frame


@pytest.mark.notebook
def test_a_one_axis_gyro_and_an_accelerometer_only_device_through_their_layout(tmp_path):
    """Chapters 1 and 5 on a layout that maps one gyro axis of one device and only the accelerometer of another."""
    import numpy as np

    from imuchar_helpers.pipeline.execute import run_chapter
    from imuchar_helpers.pipeline.records import write_status

    fs, n = 20.0, 13_200  # 11 min
    rng = np.random.default_rng(7)
    columns = {"t_s": np.arange(n) / fs, "rate_dps": 0.02 + 0.01 * rng.standard_normal(n),
               "ax": 0.01 + 0.002 * rng.standard_normal(n), "ay": -0.02 + 0.002 * rng.standard_normal(n),
               "az": 1.0 + 0.002 * rng.standard_normal(n)}
    pd.DataFrame(columns).to_csv(tmp_path / "run.csv", index=False, float_format="%.9g")
    (tmp_path / "layout.toml").write_text(textwrap.dedent("""
        [layout]
        name = "bench"
        [time]
        column = "t_s"
        unit = "s"
        [devices.fog.gyro]
        columns = ["rate_dps"]
        axes = ["z"]
        unit = "deg/s"
        [devices.tilt.accel]
        columns = ["ax", "ay", "az"]
        unit = "g"
    """))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "bench"\ncsv = "run.csv"\nlayout = "layout.toml"\nkind = "static"\n'
                        '[runs.model]\nseed = 3\n')
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "bench", "01_static_bias")
    metrics = json.loads((out / "bench" / "metrics" / "01_static_bias.json").read_text())
    assert set(metrics["devices"]["fog"]["gyro"]) == {"z"} and set(metrics["devices"]["tilt"]) == {"accel"}
    assert metrics["devices"]["fog"]["gyro"]["z"]["bias_deg_s"] == pytest.approx(columns["rate_dps"].mean(), rel=1e-9)
    text = visible_text(out / "bench" / "01_static_bias.ipynb")
    assert "fog: gyro (z); tilt: accelerometer (x, y, z)" in text
    assert "**fog** gyro: the bias (z axis) is" in text and "the z axis carries gravity and reads +9.8" in text
    assert not thesis_phrases(out / "bench" / "01_static_bias.ipynb")

    # the build runs 05 after 02; without 02's file it measures itself
    write_status(out / "bench", "02_allan_variance", "ok")
    assert run_chapter(manifest, out, "bench", "05_gyro_model")
    model = json.loads((out / "bench" / "metrics" / "05_gyro_model.json").read_text())
    assert list(model["model"]) == ["fog"], "the accelerometer-only device is not simulated"
    assert set(model["model"]["fog"]["recovered"]["measured"]) == {"z"}
    options = model["options"]["05_gyro_model"]
    assert options["values"]["seed"] == 3 and options["from_manifest"] == ["seed"]
    found = thesis_phrases(out / "bench" / "05_gyro_model.ipynb")
    assert not found, found
