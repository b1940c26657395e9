"""`make pdf`: the companion prints to a PDF whose pages carry the figures (rendered with pdftoppm and looked at)."""

from __future__ import annotations

import shutil
import subprocess
import textwrap

import numpy as np
import pytest
from PIL import Image

from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.pipeline.execute import run_chapter
from imuchar_helpers.pipeline.report import chromium_binary, print_pdf, write_companion, write_index


@pytest.mark.notebook
def test_pdf_pages_contain_the_figures(tmp_path, simple_run):
    if chromium_binary() is None or not shutil.which("pdftoppm") or not shutil.which("pdfimages"):
        pytest.skip("the PDF test needs Debian's chromium and poppler-utils (apt-get install chromium poppler-utils)")
    csv, layout, _ = simple_run
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "fixture"
        csv = "{csv.name}"
        layout = "{layout.name}"
        kind = "static"
        chapters = ["01_static_bias"]
    """))
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "fixture", "01_static_bias")
    runs = load_manifest(manifest)
    write_index(runs, out)
    pdf = print_pdf(write_companion(runs, out), out / "report.pdf")
    listing = subprocess.run(["pdfimages", "-list", str(pdf)], capture_output=True, text=True, check=True).stdout
    images = [line for line in listing.splitlines()[2:] if line.split()[2] == "image"]
    assert len(images) >= 2, "the static chapter's two figures (gyro, accelerometer) are in the PDF"
    subprocess.run(["pdftoppm", "-r", "40", "-png", str(pdf), str(tmp_path / "page")], check=True)
    pages = sorted(tmp_path.glob("page-*.png"))
    assert len(pages) >= 2
    # A page with a figure has a large block of non-white pixels (the plotted envelopes); a text page does not.
    coloured = []
    for page in pages:
        pixels = np.asarray(Image.open(page).convert("RGB"), dtype=int)
        saturation = pixels.max(axis=2) - pixels.min(axis=2)
        coloured.append(float((saturation > 60).mean()))
    assert sum(c > 0.01 for c in coloured) >= 2 and min(coloured) < 0.001, f"figure pages vs text pages: {coloured}"
