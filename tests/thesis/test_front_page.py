"""The thesis's section of the front page: every published number beside its recomputation, and the errata."""

from __future__ import annotations

import json

from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.metrics import FORMAT_VERSION
from imuchar_helpers.pipeline.dashboard import load_metrics
from imuchar_helpers.pipeline.report import write_index
from imuchar_helpers.thesis.errata import arw_note, table4_header_note
from imuchar_helpers.thesis.front_page import comparison_table

from conftest import ROOT


def _identity(run) -> dict:  # what merge_metrics adds to the chapters' metrics
    return {"format_version": FORMAT_VERSION, "run_id": run.id, "title": run.title, "kind": run.kind, "synthetic": True,
            "source": {"path": "x.csv", "sha256": None}, "chapters": {},
            "provenance": {"git_commit": "unknown", "python": "3", "packages": {}}}


def _built(tmp_path):
    runs = load_manifest(ROOT / "data/runs.toml")
    static = next(r for r in runs if r.id == "replica-static")
    sine = next(r for r in runs if r.id == "replica-sine")
    term = {"value": 0.25, "lower": 0.24, "upper": 0.26, "method": "slope", "reason": None}
    (tmp_path / static.id).mkdir()
    (tmp_path / static.id / "metrics.json").write_text(json.dumps(_identity(static) | {"devices": {"epson": {"gyro": {
        "x": {"bias_deg_s": 0.0355, "std_deg_s": 0.012, "arw_deg_rt_hr": term,
              "bias_instability_deg_hr": {"value": None, "reason": "no flat region"}}}}}}))
    (tmp_path / sine.id).mkdir()
    (tmp_path / sine.id / "metrics.json").write_text(json.dumps(_identity(sine) | {
        "vibration": {"1/8 g_rms": {"epson": {"gyro": {"x": {"std": 0.0116, "mean": 0.0452}}}}}}))
    return runs


def test_the_table_of_published_numbers_from_metrics(tmp_path):
    runs = _built(tmp_path)
    thesis = comparison_table([r for r in runs if r.thesis], lambda run: load_metrics(tmp_path, run))
    epson_x = (thesis.device == "epson") & (thesis.axis == "x")
    arw = thesis[(thesis.table == "Table 2") & (thesis.quantity == "ARW") & epson_x].iloc[0]
    assert arw["thesis"] == 0.0710 and arw["this project"] == 0.25
    t3 = thesis[(thesis.table == "Table 3") & (thesis.quantity == "gyro std, 1/8 g_rms") & epson_x].iloc[0]
    assert t3["thesis"] == 0.0116 and t3["this project"] == 0.0116 and t3["ratio"] == 1.0
    assert len(thesis[thesis.table == "Table 4"]) == 2 * 2 * 3 * 4
    assert list(thesis["table"].drop_duplicates()) == ["Table 1", "Table 2", "Table 3", "Table 4"]
    assert list(thesis[thesis.table.isin(["Table 1", "Table 2"])]["device"].drop_duplicates()) == ["epson", "sbg"]


def test_the_front_page_shows_the_section_only_with_a_thesis_run(tmp_path):
    runs = _built(tmp_path)
    page = write_index(runs, tmp_path).read_text()
    assert "What the thesis got wrong" in page and '<h2 id="thesis">' in page
    assert "A reproducible companion to K. H. Young" in page
    mine = [r for r in runs if not r.thesis]
    page = write_index(mine, tmp_path).read_text()
    assert "thesis" not in page.lower() and "Young" not in page


def test_the_errata_are_decided_once_and_worded_per_place():
    assert arw_note("epson", "z", "chapter") == "thesis value ~10× its x and y with the same std: a reading error"
    assert arw_note("epson", "z", "front_page") == "thesis value ~10× its x and y: a reading error"
    formula = "thesis formula A2 garbled; ARW = 60·N"
    assert arw_note("sbg", "z", "front_page") == arw_note("epson", "x", "front_page") == formula
    assert table4_header_note("random", "std", 2) and not table4_header_note("random", "std", 3)
    assert not table4_header_note("sine", "std", 0) and not table4_header_note("random", "mean", 0)
