"""make report's estimate: rows from the record's size (or its cache), one line per run about to be built."""

from __future__ import annotations

import gzip
import textwrap

import pytest

from imuchar_helpers.io.cache import cached_run
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.pipeline.estimate import estimate, estimated_rows

from conftest import SIMPLE_LAYOUT, write_simple_csv


@pytest.mark.slow
def test_rows_from_the_size_within_a_few_percent_and_exact_from_the_cache(tmp_path):
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=20_000)
    rows, how = estimated_rows(csv)
    assert abs(rows / 20_000 - 1) < 0.05 and how == "estimated from the size"
    gz = tmp_path / "run.csv.gz"
    gz.write_bytes(gzip.compress(csv.read_bytes()))
    assert abs(estimated_rows(gz)[0] / 20_000 - 1) < 0.05
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    cached_run(csv, load_layout(tmp_path / "simple.toml"), root=tmp_path / "out" / ".cache")
    assert estimated_rows(csv, tmp_path / "out" / ".cache") == (20_000, "cached")


def test_one_line_per_run_to_build(tmp_path):
    write_simple_csv(tmp_path / "run.csv", n=5000)
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "r"\ncsv = "run.csv"\nlayout = "simple.toml"\nkind = "static"\n')
    lines = estimate(manifest, tmp_path / "reports")
    assert (len(lines) == 1 and lines[0].startswith("estimate r: ")
            and "× 6 channels, chapters 01 02 05: about" in lines[0])
    for chapter in ("01_static_bias", "02_allan_variance", "05_gyro_model"):
        (tmp_path / "reports" / "r").mkdir(parents=True, exist_ok=True)
        (tmp_path / "reports" / "r" / f"{chapter}.html").write_text("built")
    assert estimate(manifest, tmp_path / "reports") == [], "a run that is up to date is not announced"
