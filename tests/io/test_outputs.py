"""Writing a chapter's outputs: canonical, atomic, and checked against the file's contract before it is written."""

from __future__ import annotations

import dataclasses
import json

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.outputs import ChapterOutputs, canonical_json, write_json
from imuchar_helpers.metrics import FORMAT_VERSION, check_written, read_metrics
from imuchar_helpers.pipeline.records import write_status
from imuchar_helpers.pipeline.report import merge_metrics

GYRO_X = {"devices": {"imu": {"gyro": {"x": {"bias_deg_s": 0.1, "std_deg_s": 0.01}}}}}
WRITE_FIX = r"not written: describe the key in imuchar_helpers/data/metrics\.schema\.json"


def test_a_chapters_metrics_are_canonical_and_stamped(tmp_path):
    out = ChapterOutputs(tmp_path, "01_static_bias")
    out.metrics(GYRO_X)
    out.metrics({"sample_rate_hz": 20.0})
    text = out.metrics_path.read_text()
    assert text == canonical_json({"format_version": FORMAT_VERSION, "sample_rate_hz": 20.0} | GYRO_X)
    assert read_metrics(out.metrics_path, partial=True).axis("imu", "gyro", "x").std == 0.01


@pytest.mark.parametrize(
    "entries, pattern",
    [
        ({"devices": {"imu": {"gyro": {"w": {}}}}}, r"at \['devices'\]\['imu'\]\['gyro'\]: 'w' does not match"),
        ({"allan": {"sampling": "sometimes"}}, r"at \['allan'\]\['sampling'\]: 'sometimes' is not one of"),
        ({"sample_rate_hz": float("nan")}, r"at \['sample_rate_hz'\]: None is not of type 'number'"),
        ({"fleet_lot": "A"}, r"at the top level: Additional properties are not allowed \('fleet_lot' was unexpected\)"),
        ({"devices": {"imu": {"gyro": {"x": {"noise_model": {"terms": {}, "fit_quality": {"adequate": "yes"}}}}}}},
         r"at \['devices'\]\['imu'\]\['gyro'\]\['x'\]\['noise_model'\]\['fit_quality'\]\['adequate'\]"),
    ],
    ids=["axis-w", "enum", "nan-as-null", "unknown-key", "nested"],
)
def test_a_bad_metrics_write_fails_naming_the_file_the_key_and_the_fix(tmp_path, entries, pattern):
    out = ChapterOutputs(tmp_path, "02_allan_variance")
    out.metrics(GYRO_X)
    before = out.metrics_path.read_text()
    with pytest.raises(ImucharError, match=r"metrics/02_allan_variance\.json: " + pattern + ".*" + WRITE_FIX) as info:
        out.metrics(entries)
    assert "\n" not in str(info.value)
    assert out.metrics_path.read_text() == before, "nothing is written"
    out.metrics({"sample_rate_hz": 20.0})  # the refused entries are not kept for the next write
    want = {"format_version": FORMAT_VERSION, "sample_rate_hz": 20.0} | GYRO_X
    assert json.loads(out.metrics_path.read_text()) == want


def test_write_json_checks_before_it_writes(tmp_path):
    path = tmp_path / "doc.json"
    write_json(path, {"format_version": FORMAT_VERSION, "nyquist_hz": 10.0}, check=lambda doc, where: None)
    with pytest.raises(ImucharError, match=r"doc\.json: at \['nyquist_hz'\]: -1\.0 is less than or equal to"):
        write_json(path, {"format_version": FORMAT_VERSION, "nyquist_hz": -1.0},
                   check=lambda doc, where: check_written(doc, where=where, partial=True))
    assert json.loads(path.read_text())["nyquist_hz"] == 10.0


def test_a_merge_the_contract_refuses_is_not_written_and_names_the_key(tmp_path, simple_run):
    csv, layout, _ = simple_run
    (tmp_path / "runs.toml").write_text(f'[[runs]]\nid = "r"\ncsv = "{csv.name}"\nlayout = "{layout.name}"\n'
                                        'kind = "static"\n')
    (run,) = load_manifest(tmp_path / "runs.toml")
    out = tmp_path / "reports" / "r"
    ChapterOutputs(out, "01_static_bias").metrics(GYRO_X)
    write_status(out, "01_static_bias", "ok")
    merged = merge_metrics(run, out)
    assert read_metrics(out / "metrics.json").to_json() == merged
    (out / "metrics.json").unlink()
    with pytest.raises(ImucharError, match=r"reports/r/metrics\.json: at \['synthetic'\]: 'yes' is not of type "
                       r"'boolean'; " + WRITE_FIX):
        merge_metrics(dataclasses.replace(run, synthetic="yes"), out)
    assert not (out / "metrics.json").exists()
