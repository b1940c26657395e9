"""The chapter notebooks: committed clean, tagged for papermill, and executed on short fixtures."""

from __future__ import annotations

import json
import re
import subprocess
import textwrap

import nbformat
import numpy as np
import pytest

from imuchar_helpers.pipeline.execute import run_chapter

from conftest import ROOT, write_simple_csv

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_notebooks_have_no_outputs_and_a_parameters_cell(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), f"{path.name} has outputs; clear them"
    parameters = [c for c in code if "parameters" in c.metadata.get("tags", [])]
    assert len(parameters) == 1, f"{path.name} needs exactly one cell tagged 'parameters'"
    assert code.index(parameters[0]) == 0, "the parameters cell comes first"
    for line in parameters[0].source.splitlines():
        assert not line.strip() or line.lstrip().startswith("#") or re.match(r"^\w+: \w+ = .+  # .+", line), (
            f"{path.name}: parameters are typed, commented literals: {line!r}"
        )
    # Thin notebooks: no cell defines a function of more than a few lines.
    for cell in code:
        for match in re.finditer(r"^def \w+\(.*?(?=^\S|\Z)", cell.source, flags=re.S | re.M):
            assert match.group(0).count("\n") <= 6, f"{path.name} defines a long function; move it to imuchar_helpers"


def _manifest(tmp_path, csv, layout, run_id="fixture", kind="static") -> object:
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "{run_id}"
        csv = "{csv.name}"
        layout = "{layout.name}"
        kind = "{kind}"
    """))
    return manifest


@pytest.mark.notebook
def test_static_chapter_executes_and_writes_the_right_numbers(tmp_path, simple_run):
    csv, layout, cols = simple_run
    manifest = _manifest(tmp_path, csv, layout)
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "fixture", "01_static_bias")
    metrics = json.loads((out / "fixture" / "metrics" / "01_static_bias.json").read_text())
    gyro_x = metrics["devices"]["imu"]["gyro"]["x"]
    assert gyro_x["bias_deg_s"] == pytest.approx(np.degrees(cols["gx"]).mean(), rel=1e-12)
    assert gyro_x["std_deg_s"] == pytest.approx(np.degrees(cols["gx"]).std(ddof=1), rel=1e-9)
    accel_z = metrics["devices"]["imu"]["accel"]["z"]
    assert accel_z["bias_m_s2"] == pytest.approx(9.80665 * cols["az"].mean(), rel=1e-12)
    assert metrics["timing"]["n_samples"] == 400
    assert metrics["timing"]["mean_rate_hz"] == pytest.approx(20.0)
    page = (out / "fixture" / "01_static_bias.html").read_text()
    assert "data:image/png;base64" in page, "figures are embedded"
    assert not re.search(r"<script[^>]+src=\"https?:", page), "no scripts from the network"
    assert not re.search(r"<link[^>]+href=\"https?:", page), "no styles from the network"
    assert (out / "fixture" / "tables" / "01_static_bias_bias_std.csv").is_file()
    assert not (out / "fixture" / ".staging").exists()

    # Repeatable: a second build of the same inputs gives byte-identical metrics and tables, and images without
    # timestamps.
    again = tmp_path / "again"
    assert run_chapter(manifest, again, "fixture", "01_static_bias")
    for relative in ("metrics/01_static_bias.json", "tables/01_static_bias_bias_std.csv"):
        assert (out / "fixture" / relative).read_bytes() == (again / "fixture" / relative).read_bytes(), relative
    nb = nbformat.read(out / "fixture" / "01_static_bias.ipynb", as_version=4)
    nb_again = nbformat.read(again / "fixture" / "01_static_bias.ipynb", as_version=4)
    images = [o["data"]["image/png"] for c in nb.cells for o in c.get("outputs", [])
              if "image/png" in o.get("data", {})]
    images_again = [o["data"]["image/png"] for c in nb_again.cells for o in c.get("outputs", [])
                    if "image/png" in o.get("data", {})]
    assert images and images == images_again, "figures are byte-identical between builds"
    import base64

    assert all(b"tIME" not in base64.b64decode(png) for png in images), "no timestamp chunk in the PNGs"


@pytest.mark.slow
@pytest.mark.notebook
def test_make_report_survives_a_bad_run_and_rebuilds_nothing_the_second_time(tmp_path, simple_layout):
    good, bad = tmp_path / "good.csv", tmp_path / "bad.csv"
    write_simple_csv(good, n=300)
    write_simple_csv(bad, n=300)
    lines = bad.read_text().splitlines()
    lines[100] = lines[100].replace(lines[100].split(",")[3], "oops", 1)
    bad.write_text("\n".join(lines) + "\n")
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "good"
        csv = "good.csv"
        layout = "{simple_layout.name}"
        kind = "static"
        chapters = ["01_static_bias"]
        [[runs]]
        id = "bad"
        csv = "bad.csv"
        layout = "{simple_layout.name}"
        kind = "static"
        chapters = ["01_static_bias"]
    """))
    out = tmp_path / "out"
    make = ["make", "--no-print-directory", "-C", str(ROOT), "report", f"RUNS={manifest}", f"OUT={out}"]
    first = subprocess.run(make, capture_output=True, text=True)
    assert first.returncode != 0
    failed = [line for line in first.stderr.splitlines() if line.startswith("FAILED")]
    assert failed == [f"FAILED bad/01_static_bias: {bad} line 101, column 4 (imu gyro z): 'oops' is not a number; "
                      "fix the cell or check the layout's column map"]
    assert "Traceback" not in first.stdout + first.stderr
    assert (out / "good" / "01_static_bias.html").is_file()
    index = (out / "index.html").read_text()
    assert "failed" in index and "&#x27;oops&#x27; is not a number" in index
    assert "report: 1 run(s) built, 1 failed" in first.stdout
    built = (out / "good" / "01_static_bias.html").stat().st_mtime_ns
    second = subprocess.run(make, capture_output=True, text=True)
    assert "running good/" not in second.stderr, "an up-to-date run is not rebuilt"
    assert (out / "good" / "01_static_bias.html").stat().st_mtime_ns == built
