"""The fleet chapter from synthetic metrics.json files: tables, verdicts, fleet.json, the lot's make target and front
page.
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from imuchar_helpers.chapters import fleet as fl
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.fleet_metrics import FLEET_FORMAT_VERSION, StaleFleetError, read_fleet
from imuchar_helpers.io.manifest import load_manifest, lot_slug
from imuchar_helpers.io.outputs import ChapterOutputs, canonical_json
from imuchar_helpers.metrics import FORMAT_VERSION

LOT = 'BMI088 "batch" 3; $(rm -rf x) `id` ünïcode'
NOISY = "unit05"
DATASHEET = """
[device]
name = "imu"
model = "test part"
source = "made up for the test"

[gyro]
arw_deg_rt_hr = 0.3
bias_instability_deg_hr = 8.0
range_deg_s = 500.0
"""


def _term(value, rel=0.02, upper=None):
    if value is None:
        return {"value": None, "lower": None, "upper": upper, "method": "slope", "reason": "not resolved"}
    return {"value": value, "lower": value * (1 - rel), "upper": value * (1 + rel), "method": "slope", "reason": None}


def _metrics(unit: str, rng) -> dict:
    noisy = 3.0 if unit == NOISY else 1.0
    gyro, accel = {}, {}
    for axis in "xyz":
        arw = 0.2 * noisy * np.exp(0.05 * rng.standard_normal())
        gyro[axis] = {"bias_deg_s": 0.01 * rng.standard_normal(), "std_deg_s": arw / 60 * np.sqrt(10.0),
                      "arw_deg_rt_hr": _term(arw), "bias_instability_deg_hr": _term(None, upper=9.0),
                      "rrw_deg_hr_rt_hr": _term(None, upper=80.0)}
        accel[axis] = {"bias_m_s2": (9.80665 if axis == "z" else 0.0) + 0.01 * rng.standard_normal(),
                       "std_m_s2": 0.002 * np.exp(0.05 * rng.standard_normal()),
                       "vrw_m_s_rt_hr": _term(0.04 * np.exp(0.05 * rng.standard_normal()))}
    return {"format_version": FORMAT_VERSION, "run_id": unit, "title": unit, "kind": "static", "synthetic": True,
            "source": {"path": "unit.csv", "sha256": None}, "chapters": {"01_static_bias": "ok",
                                                                         "02_allan_variance": "ok"},
            "provenance": {"git_commit": "test", "python": "3", "packages": {}},
            "devices": {"imu": {"gyro": gyro, "accel": accel}}}


@pytest.fixture
def lot_reports(tmp_path):
    """A manifest of 12 units of one lot (one noisier), their metrics.json under reports/, and a datasheet."""
    (tmp_path / "sheet.toml").write_text(DATASHEET)
    entries, rng = [], np.random.default_rng(5)
    units = [f"unit{i:02d}" for i in range(12)]
    for unit in units:
        entries.append(textwrap.dedent(f"""
            [[runs]]
            id = "{unit}"
            csv = "{unit}.csv"
            layout = "layout.toml"
            kind = "static"
            lot = {json.dumps(LOT)}
            datasheets = {{ imu = "sheet.toml" }}
        """))
        path = tmp_path / "reports" / unit / "metrics.json"
        path.parent.mkdir(parents=True)
        path.write_text(canonical_json(_metrics(unit, rng)))
    manifest = tmp_path / "runs.toml"
    manifest.write_text("".join(entries))
    return manifest, tmp_path / "reports", units


@pytest.mark.slow
def test_lot_analysis_names_the_noisy_unit(lot_reports):
    manifest, reports, units = lot_reports
    lot = fl.load_lot(manifest, LOT, reports)
    assert lot.units == tuple(units) and lot.missing == () and lot.devices == ("imu",)
    analysis = fl.analyse_lot(lot)
    for axis in "xyz":
        for key in ("arw_deg_rt_hr", "std_deg_s"):
            stats = analysis[("imu", "gyro", axis, key)]
            assert stats.outliers == (NOISY,) and NOISY in stats.outside and stats.interval.n == 11
        assert analysis[("imu", "gyro", axis, "bias_instability_deg_hr")].n_values == 0
        assert analysis[("imu", "accel", axis, "vrw_m_s_rt_hr")].outliers == ()
    units_long = fl.unit_rows(lot, analysis)
    rows = fl.lot_rows(lot, analysis)
    verdicts = fl.unit_verdicts(lot, units_long)
    assert verdicts.loc[NOISY, "verdict"] == "worse than datasheet (outlier)"
    assert "ARW x, y, z" in verdicts.loc[NOISY, "worse than datasheet"]
    assert (verdicts.drop(index=NOISY)["verdict"] == "meets datasheet").all()
    verdict = fl.lot_verdict(lot, units_long, rows)
    assert verdict.code == "fail" and verdict.worse == (NOISY,) and verdict.outliers == (NOISY,)
    assert NOISY in verdict.sentence and LOT in verdict.sentence

    table = fl.units_table(lot, analysis, "imu", "gyro", "x")
    assert list(table.index) == units and "⚑" in table.loc[NOISY, "ARW [deg/√h]"]
    assert table.loc["unit00", "bias instability [deg/h]"].startswith("not resolved (< 9")
    shown = fl.lot_table(rows, "imu", "gyro")
    assert shown.loc[("x", "ARW [deg/√h]"), "outliers"] == NOISY
    doc = json.loads(canonical_json(fl.fleet_json(lot, analysis, verdict, coverage=0.95, confidence=0.90, alpha=0.05)))
    assert doc["lot"] == LOT and doc["slug"] == lot_slug(LOT) and doc["verdict"]["code"] == "fail"
    assert doc["devices"]["imu"]["gyro"]["y"]["arw_deg_rt_hr"]["outliers"] == [NOISY]
    assert fl.figure_terms(analysis, "imu", "gyro") == ["bias_deg_s", "std_deg_s", "arw_deg_rt_hr"]
    fig = fl.term_figure(lot, analysis, "imu", "gyro", "arw_deg_rt_hr")
    assert len(fig.axes) == 3 and fig.axes[0].get_xscale() == "log"


def _lot_document(lot_reports):
    manifest, reports, _ = lot_reports
    lot = fl.load_lot(manifest, LOT, reports)
    analysis = fl.analyse_lot(lot)
    verdict = fl.lot_verdict(lot, fl.unit_rows(lot, analysis), fl.lot_rows(lot, analysis))
    return lot, analysis, verdict


def test_fleet_json_is_versioned_written_checked_and_read_back_typed(lot_reports, tmp_path):
    lot, analysis, verdict = _lot_document(lot_reports)
    out = ChapterOutputs(tmp_path / "lot", "06_fleet")
    path = fl.write_fleet(out, lot, analysis, verdict, coverage=0.95, confidence=0.90, alpha=0.05)
    assert path == tmp_path / "lot" / "fleet.json"
    doc = json.loads(path.read_text())
    assert doc["format_version"] == FLEET_FORMAT_VERSION
    want = fl.fleet_json(lot, analysis, verdict, coverage=0.95, confidence=0.90, alpha=0.05)
    assert path.read_text() == canonical_json(want)
    fleet = read_fleet(path)
    assert fleet.to_json() == doc, "the typed records lose nothing"
    assert (fleet.lot, fleet.verdict.code, fleet.verdict.outliers) == (LOT, "fail", (NOISY,))
    arw = fleet.term("imu", "gyro", "y", "arw_deg_rt_hr")
    assert arw.outliers == (NOISY,) and arw.scale == "log" and arw.tolerance_interval.n == 11
    assert fleet.term("imu", "gyro", "y", "bias_instability_deg_hr").tolerance_interval is None
    assert fleet.term("imu", "magnetometer", "y", "arw_deg_rt_hr") is None


@pytest.mark.parametrize(
    "change, pattern",
    [
        (lambda d: d["verdict"].update(code="maybe"), r"at \['verdict'\]\['code'\]: 'maybe' is not one of"),
        (lambda d: d["devices"]["imu"]["gyro"]["x"]["arw_deg_rt_hr"].update(scale="cubic"),
         r"at \['devices'\]\['imu'\]\['gyro'\]\['x'\]\['arw_deg_rt_hr'\]\['scale'\]"),
        (lambda d: d.update(alpha=None), r"at \['alpha'\]: None is not of type 'number'"),
        (lambda d: d.update(lots=[]), r"at the top level: Additional properties are not allowed \('lots' was"),
    ],
    ids=["verdict-code", "scale", "nan-alpha", "unknown-key"],
)
@pytest.mark.slow
def test_a_bad_fleet_json_is_not_written_and_names_the_key(lot_reports, tmp_path, monkeypatch, change, pattern):
    lot, analysis, verdict = _lot_document(lot_reports)
    good = fl.fleet_json

    def broken(*args, **kwargs):
        document = json.loads(canonical_json(good(*args, **kwargs)))
        change(document)
        return document

    monkeypatch.setattr(fl, "fleet_json", broken)
    out = ChapterOutputs(tmp_path / "lot", "06_fleet")
    with pytest.raises(ImucharError, match=r"fleet\.json: " + pattern + r".*not written: describe the key in "
                       r"imuchar_helpers/data/fleet\.schema\.json") as info:
        fl.write_fleet(out, lot, analysis, verdict, coverage=0.95, confidence=0.90, alpha=0.05)
    assert "\n" not in str(info.value) and not (tmp_path / "lot" / "fleet.json").exists()


def test_an_old_unversioned_fleet_json_shows_as_stale_in_one_line(lot_reports, tmp_path):
    from imuchar_helpers.pipeline.fleet import lot_dir, lots_section
    from imuchar_helpers.pipeline.records import write_status

    manifest, reports, _ = lot_reports
    lot, analysis, verdict = _lot_document(lot_reports)
    old = fl.fleet_json(lot, analysis, verdict, coverage=0.95, confidence=0.90, alpha=0.05)
    old.pop("format_version")
    folder = lot_dir(reports, LOT)
    (folder / "fleet.json").parent.mkdir(parents=True, exist_ok=True)
    (folder / "fleet.json").write_text(canonical_json(old))
    write_status(folder, "06_fleet", "ok")
    with pytest.raises(StaleFleetError, match=r"fleet\.json: no format_version: written by an older imuchar; "
                       r"the next make report rebuilds the lot's chapter"):
        read_fleet(folder / "fleet.json")
    section = lots_section(load_manifest(manifest), reports)
    assert "<b>stale</b><br>" in section and "no format_version: written by an older imuchar" in section
    (folder / "fleet.json").write_text("{")
    section = lots_section(load_manifest(manifest), reports)
    assert "<b>error</b><br>" in section and "fleet.json: not valid JSON" in section


def test_a_clean_lot_passes_and_a_missing_unit_is_listed(lot_reports):
    manifest, reports, units = lot_reports
    rng = np.random.default_rng(9)
    for unit in units:
        metrics = _metrics("clean", rng) | {"run_id": unit}  # clean noise, the unit's own id
        (reports / unit / "metrics.json").write_text(canonical_json(metrics))
    (reports / "unit03" / "metrics.json").unlink()
    lot = fl.load_lot(manifest, lot_slug(LOT), reports)  # found by its folder name too
    analysis = fl.analyse_lot(lot)
    units_long, rows = fl.unit_rows(lot, analysis), fl.lot_rows(lot, analysis)
    verdict = fl.lot_verdict(lot, units_long, rows)
    assert lot.missing == ("unit03",)
    assert verdict.code == "pass", verdict.sentence
    assert "not built: unit03" in verdict.sentence
    assert fl.unit_verdicts(lot, units_long).loc["unit03", "verdict"] == "not built"


def test_find_lot_errors(lot_reports):
    manifest, reports, _ = lot_reports
    with pytest.raises(ImucharError, match="no lot called 'other'"):
        fl.load_lot(manifest, "other", reports)


def _manifest(tmp_path, *entries) -> object:
    text = "".join(textwrap.dedent(f"""
        [[runs]]
        id = "{run_id}"
        csv = "a.csv"
        layout = "l.toml"
        kind = "{kind}"
    """) + extra + "\n" for run_id, kind, extra in entries)
    path = tmp_path / "runs.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("extra, message", [
    ("lot = 3", "must be a non-empty name"),
    ("lot = '   '", "must be a non-empty name"),
    ('lot = "a\\nb"', "one line"),
    ("lot = '" + "x" * 121 + "'", "at most 120"),
])
def test_manifest_rejects_bad_lot_names(tmp_path, extra, message):
    with pytest.raises(ImucharError, match=message):
        load_manifest(_manifest(tmp_path, ("u1", "static", extra)))


def test_manifest_lot_rules(tmp_path):
    with pytest.raises(ImucharError, match="a lot groups the static runs"):
        load_manifest(_manifest(tmp_path, ("u1", "sine", 'lot = "A"')))
    with pytest.raises(ImucharError, match="would share the report folder 'lots/batch-3'"):
        load_manifest(_manifest(tmp_path, ("u1", "static", 'lot = "Batch 3"'), ("u2", "static", 'lot = "batch-3"')))
    with pytest.raises(ImucharError, match="run id 'lots'"):
        load_manifest(_manifest(tmp_path, ("lots", "static", ""), ("u2", "static", 'lot = "A"')))
    runs = load_manifest(_manifest(tmp_path, ("u1", "static", 'lot = " A "'), ("u2", "static", "")))
    assert runs[0].lot == "A" and runs[1].lot is None


@pytest.mark.parametrize("name, slug", [("BMI088 batch 3", "bmi088-batch-3"), ("Çà/..\\x", "ca-x"), ("日本", "lot"),
                                        ("../../etc", "etc")])
def test_lot_slug_is_file_safe(name, slug):
    assert lot_slug(name) == slug


def test_plan_has_a_lot_target_and_keeps_the_name_out_of_the_makefile(lot_reports):
    from imuchar_helpers.pipeline.plan import plan

    manifest, reports, units = lot_reports
    text = plan(manifest, reports).read_text()
    slug = lot_slug(LOT)
    rule = [line for line in text.splitlines() if line.startswith(f"done/lots/{slug}/06_fleet.ok:")]
    assert len(rule) == 1 and f"inputs/lots/{slug}/06_fleet.sha256" in rule[0]
    assert all(f"done/{u}/metrics.ok" in rule[0] for u in units)
    assert f"--lot {slug}" in text and "BMI088" not in text and "rm -rf" not in text
    assert f"done/lots/{slug}/06_fleet.ok" in next(line for line in text.splitlines() if line.startswith("all:"))
    stamp = reports / ".build" / "inputs" / "lots" / slug / "06_fleet.sha256"
    first = stamp.read_text()
    # The lot's membership is an input: a unit leaving the lot changes the chapter's digest.
    manifest.write_text(manifest.read_text().replace(f"lot = {json.dumps(LOT)}", "", 1))
    plan(manifest, reports)
    assert stamp.read_text() != first


@pytest.mark.notebook
def test_fleet_chapter_executes_and_the_front_page_shows_the_verdict(lot_reports):
    from imuchar_helpers.pipeline.fleet import run_fleet
    from imuchar_helpers.pipeline.report import write_index

    manifest, reports, _ = lot_reports
    folder = reports / "lots" / lot_slug(LOT)
    assert run_fleet(manifest, reports, lot_slug(LOT))
    page = (folder / "06_fleet.html").read_text()
    assert "data:image/png;base64" in page and NOISY in page
    doc = json.loads((folder / "fleet.json").read_text())
    assert doc["verdict"]["code"] == "fail" and doc["verdict"]["outliers"] == [NOISY]
    for name in ("units", "lot", "unit_verdicts"):
        assert (folder / "tables" / f"06_fleet_{name}.csv").is_file()
    index = write_index(load_manifest(manifest), reports).read_text()
    assert f'href="lots/{lot_slug(LOT)}/06_fleet.html"' in index
    assert "$(rm -rf x)" in index and "<b>fail</b>" in index and "`id` ünïcode" in index
    assert '"batch"' not in index  # quotes escaped


def test_a_lot_with_nothing_built_still_gives_its_tables(lot_reports):
    manifest, reports, units = lot_reports
    for unit in units:
        (reports / unit / "metrics.json").unlink()
    lot = fl.load_lot(manifest, LOT, reports)
    analysis = fl.analyse_lot(lot)
    units_long, rows = fl.unit_rows(lot, analysis), fl.lot_rows(lot, analysis)
    assert analysis == {} and units_long.empty and rows.empty
    assert (fl.unit_verdicts(lot, units_long)["verdict"] == "not built").all()
    verdict = fl.lot_verdict(lot, units_long, rows)
    assert verdict.code == "not built" and "0 of 12 units built" in verdict.sentence


def test_front_page_shows_a_failed_lot_with_its_reason_escaped(lot_reports):
    from imuchar_helpers.pipeline.fleet import lot_dir, lot_summary, lots_section
    from imuchar_helpers.pipeline.records import write_status
    from imuchar_helpers.pipeline.summary import summary

    manifest, reports, _ = lot_reports
    runs = load_manifest(manifest)
    assert "(not built)" in lots_section(runs, reports)
    write_status(lot_dir(reports, LOT), "06_fleet", "failed", "bad <b>thing</b> & more")
    section = lots_section(runs, reports)
    assert "✘ failed" in section and "bad &lt;b&gt;thing&lt;/b&gt; &amp; more" in section
    assert "06_fleet.html" not in section
    assert lot_summary(runs, reports) == (", 0 lot(s) built, 1 failed", 1)
    assert summary(manifest, reports) == 1  # a failed lot fails the build


def test_a_lot_of_one_unit_is_never_homogeneous(tmp_path):
    (tmp_path / "reports" / "solo").mkdir(parents=True)
    (tmp_path / "reports" / "solo" / "metrics.json").write_text(
        canonical_json(_metrics("solo", np.random.default_rng(1))))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "solo"\ncsv = "solo.csv"\nlayout = "layout.toml"\nkind = "static"\nlot = '
                        '"one"\n')
    lot = fl.load_lot(manifest, "one", tmp_path / "reports")
    analysis = fl.analyse_lot(lot)
    verdict = fl.lot_verdict(lot, fl.unit_rows(lot, analysis), fl.lot_rows(lot, analysis))
    assert verdict.code == "one unit", verdict
    assert "homogeneous" not in verdict.sentence and "no unit stands out" not in verdict.sentence
    assert "at least two units" in verdict.sentence


def test_a_units_metrics_naming_another_run_is_refused(lot_reports):
    manifest, reports, units = lot_reports
    other = json.loads((reports / units[1] / "metrics.json").read_text())
    (reports / units[0] / "metrics.json").write_text(canonical_json(other))  # unit01's file copied into unit00
    with pytest.raises(ImucharError, match="names run 'unit01', not the unit 'unit00'"):
        fl.load_lot(manifest, LOT, reports)
