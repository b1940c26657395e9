"""The published noise terms of a record with known terms, through the real build (slow).

A 5 h, 100 Hz six-channel record (gyro N 0.15 deg/√h, B 5 deg/h, K 20/25/30
deg/h/√h on x/y/z; accelerometer VRW 0.05 m/s/√h, B 0.05 mg) goes through
``python -m imuchar_helpers.pipeline report`` with a layout and a manifest, and the
values in its ``metrics.json`` are checked against the truth. ``make validate``
(``bench/validate_report.py``) does the same on more records and prints the table.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


def _validate_report():
    spec = importlib.util.spec_from_file_location("validate_report", ROOT / "bench" / "validate_report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_published_terms_of_a_known_record_through_the_build(tmp_path):
    vr = _validate_report()
    (tmp_path / "known6.toml").write_text(vr.LAYOUT, encoding="utf-8")
    csv = tmp_path / "known0.csv"
    vr.write_record(csv, 5.0, 100.0, seed=0)
    manifest = tmp_path / "runs.toml"
    manifest.write_text(vr.manifest_text([("known-0", csv)]), encoding="utf-8")
    code, log = vr.build(manifest, tmp_path / "reports", jobs=1)
    assert code == 0, log[-2000:]
    rows = vr.published(tmp_path / "reports" / "known-0" / "metrics.json")
    by_key = {}
    for row in rows:
        by_key.setdefault(row["key"], []).append(row)
    for key in ("arw_deg_rt_hr", "vrw_m_s_rt_hr", "bias_instability_deg_hr", "bias_instability_mg"):
        assert all(r["within"] for r in by_key[key]), by_key[key]
    # K's spread over a 5 h record is about 20 %: all three within 35 % happens in about 3 records of 4.
    assert sum(r["within"] for r in by_key["rrw_deg_hr_rt_hr"]) >= 2, by_key["rrw_deg_hr_rt_hr"]
    assert sum(r["bounds_hold"] for r in rows) >= len(rows) / 2
