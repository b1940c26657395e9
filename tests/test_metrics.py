"""The metrics contract (imuchar_helpers.metrics and data/metrics.schema.json).

Fast: the schema is valid, the project's own writers produce documents it
accepts and the typed records give them back unchanged, the structures being
added (1 to 3 axes, the selected noise model, resolution, overbound) are
allowed, and bad documents are refused with one line naming the key.
Slow: every metrics.json of a real build (the replica static run, the real
phone run, the two vibration runs) validates, and the replica static run
matches its golden snapshot.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import jsonschema
import numpy as np
import pytest

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import white_noise
from imuchar_helpers.analysis.noise_terms import fit_noise_model, report_json, slope_method
from imuchar_helpers.analysis.statistics import bias_std_metrics, bias_std_table
from imuchar_helpers.analysis.timing import timing_diagnostics
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.outputs import ChapterOutputs
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.metrics import FORMAT_VERSION, RunMetrics, read_metrics, schema, validate
from imuchar_helpers.pipeline.records import write_status
from imuchar_helpers.pipeline.report import merge_metrics
from imuchar_helpers.plugins import metrics_schemas
from imuchar_helpers.terms import Term

from conftest import ROOT
from golden import GOLDEN, differences, snapshot


def test_the_schema_is_valid_json_schema_and_pins_the_version():
    jsonschema.Draft202012Validator.check_schema(schema())
    assert schema()["properties"]["format_version"] == {"const": FORMAT_VERSION}


@pytest.fixture
def written_run(tmp_path, simple_run):
    """A run whose chapter files are written by the project's own writers, merged by the build's merge."""
    csv, layout, _ = simple_run
    (tmp_path / "runs.toml").write_text(f'[[runs]]\nid = "r"\ncsv = "{csv.name}"\nlayout = "{layout.name}"\nkind = '
                                        '"static"\n')
    (run,) = load_manifest(tmp_path / "runs.toml")
    data = read_run(csv, load_layout(layout))
    out = tmp_path / "reports" / "r"
    static = ChapterOutputs(out, "01_static_bias")
    static.metrics({"timing": timing_diagnostics(data.time_s).to_dict(), "sample_rate_hz": data.sample_rate_hz})
    static.metrics({"devices": bias_std_metrics(bias_std_table(data.channels))})
    rate = white_noise(20_000, 20.0, 0.2 / 60, rng=np.random.default_rng(3))
    adev = allan_deviation(rate, 20.0)
    slope = report_json(slope_method(adev, rate_unit="deg/s"))
    fit = report_json(fit_noise_model(adev, rate_unit="deg/s"))
    allan = ChapterOutputs(out, "02_allan_variance")
    allan.metrics({"devices": {"imu": {"gyro": {"x": slope | {"fit": fit, "spikes": 0}}}},
                   "allan": {"sampling": "index"}})
    for chapter in ("01_static_bias", "02_allan_variance"):  # as the build records them: only built chapters are merged
        write_status(out, chapter, "ok")
    return run, out


def test_every_top_level_key_of_the_schema_is_a_field_of_run_metrics():
    """The plug-ins' keys (plugins.metrics_schemas) are in the schema too, and read into ``plugin_metrics``."""
    fields = set(RunMetrics.__dataclass_fields__) - {"present", "plugin_metrics"}
    plugin_keys = set(metrics_schemas())
    assert plugin_keys and not plugin_keys & fields
    assert set(schema()["properties"]) == fields | plugin_keys
    document = {"format_version": FORMAT_VERSION, **{key: {"n": 1} for key in plugin_keys}}
    metrics = RunMetrics.from_json(document, partial=True)
    assert set(metrics.plugin_metrics) == plugin_keys and metrics.to_json() == document


def test_the_projects_writers_and_merge_produce_valid_documents_that_round_trip(written_run):
    run, out = written_run
    for chapter in ("01_static_bias", "02_allan_variance"):
        part = read_metrics(out / "metrics" / f"{chapter}.json", partial=True)
        assert part.format_version == FORMAT_VERSION
    merged = merge_metrics(run, out)
    metrics = read_metrics(out / "metrics.json")
    assert metrics.to_json() == merged
    assert (metrics.run_id, metrics.kind, metrics.timing["n_samples"]) == ("r", "static", 400)
    x = metrics.axis("imu", "gyro", "x")
    assert x.bias == pytest.approx(merged["devices"]["imu"]["gyro"]["x"]["bias_deg_s"])
    arw = x.term("arw_deg_rt_hr")
    assert arw.resolved and arw.unit == "deg/√h" and arw.lower <= arw.value <= arw.upper
    assert arw.value == pytest.approx(0.2, rel=0.05)
    assert x.fit["arw_deg_rt_hr"].method.startswith("fit")
    with pytest.raises(ImucharError, match=r"metrics\.json: at the top level: 'run_id' is a required property"):
        validate({k: v for k, v in merged.items() if k != "run_id"})


def _doc(**devices) -> dict:
    return {"format_version": FORMAT_VERSION, "devices": devices}


TERM = {"value": 0.16, "lower": 0.15, "upper": 0.17, "unit": "deg/√h", "method": "selected model", "reason": None}


def test_a_chapter_file_may_carry_part_of_the_identity():
    validate({"format_version": FORMAT_VERSION, "source": {"sha256": "0" * 64}}, partial=True)
    with pytest.raises(ImucharError, match=r"\['source'\]: 'path' is a required property"):
        validate({"format_version": FORMAT_VERSION, "run_id": "r", "title": "", "kind": "static", "synthetic": False,
                  "source": {"sha256": None}, "chapters": {}, "provenance": {"git_commit": "", "python": "",
                                                                             "packages": {}}})


@pytest.mark.parametrize("axes", ["x", "z", "xy", "xyz"])
def test_one_to_three_axes_and_a_device_with_one_sensor(axes):
    validate(_doc(imu={"gyro": {a: {"bias_deg_s": 0.1, "arw_deg_rt_hr": TERM} for a in axes}}), partial=True)
    validate(_doc(imu={"accel": {a: {"bias_m_s2": 9.8, "std_m_s2": 0.01} for a in axes}}), partial=True)


def test_the_issue_10_structures_are_allowed():
    noise_model = {
        "terms": {"N": TERM | {"unit": "deg/√s"}, "B": {"value": 0.0016, "lower": 0.0015, "upper": 0.0017,
                                                        "unit": "deg/s"},
                  "K": {"value": None, "lower": None, "upper": 3e-5, "unit": "deg/s/√s"}},
        "gauss_markov": [{"sigma": 0.0028, "tau_c_s": 30.0, "unit": "deg/s", "lower": 0.002, "upper": 0.0035},
                         {"sigma": 0.001, "tau_c_s": 400.0, "unit": "deg/s", "lower": {"sigma": 0.0008,
                                                                                       "tau_c_s": 250.0},
                          "upper": {"sigma": 0.0013, "tau_c_s": None}}],
        "fit_quality": {"chi2": 41.2, "dof": 38, "p_value": 0.33, "adequate": True, "misfit_tau_s": [[300.0, 900.0]]},
        "candidates": [{"name": "N+B"},
                       {"name": "N+B+K+GM1", "terms": ["N", "B", "K"], "bic": -12.0, "selected": True}],
        "selected_by": "BIC", "tau_range_s": [0.05, 3600.0], "distrust": ["K"],
    }
    axis = {"bias_deg_s": 0.03, "arw_deg_rt_hr": TERM, "slope": {"arw_deg_rt_hr": TERM}, "noise_model": noise_model,
            "resolution": {"lsb": 0.0137, "unit": "deg/s", "levels": 18, "noise_to_lsb": 1.1, "warning": None},
            "overbound": {"terms": {"N": {"value": 0.0031, "unit": "deg/√s"}}, "inflation": {"N": 1.12, "K": None},
                          "gauss_markov": [], "tau_range_s": [0.05, 3600.0], "confidence": 0.683,
                          "report": {"arw_deg_rt_hr": 0.19}},
            "disagreements": ["the slope method's bias instability is 30 % above the selected model's"]}
    document = _doc(imu={"gyro": {"x": axis}})
    metrics = RunMetrics.from_json(document, partial=True)
    x = metrics.axis("imu", "gyro", "x")
    assert (x.noise_model.adequate is True and x.noise_model.terms["K"].resolved is False
            and x.noise_model.distrust == ("K",))
    assert x.resolution.levels == 18 and x.slope["arw_deg_rt_hr"] == Term.from_json(TERM)
    assert x.disagreements[0].startswith("the slope method's") and x.overbound.inflation["N"] == 1.12
    assert metrics.to_json() == document
    model = x.noise_model  # parsed once into typed records: no reader walks the dicts
    assert model.fit_quality.p_value == 0.33 and model.fit_quality.misfit_tau_s == ((300.0, 900.0),)
    assert model.gauss_markov[0].sigma_upper == 0.0035 and model.gauss_markov[0].tau_c_upper_s is None
    assert model.gauss_markov[1].tau_c_lower_s == 250.0 and model.gauss_markov[1].sigma_lower == 0.0008
    best = model.candidates[1]
    assert best.selected and best.terms == ("N", "B", "K") and best.extra == {"bic": -12.0}
    assert model.tau_range_s == (0.05, 3600.0) and model.trust is None and model.published_source == "model"
    assert x.overbound.terms["N"].value == 0.0031 and x.overbound.extra == {"report": {"arw_deg_rt_hr": 0.19}}
    bad = copy.deepcopy(document)
    bad["devices"]["imu"]["gyro"]["x"]["noise_model"]["fit_quality"]["adequate"] = "yes"
    with pytest.raises(ImucharError, match=r"\['noise_model'\]\['fit_quality'\]\['adequate'\]: 'yes' is not of type "
                                           r"'boolean'"):
        validate(bad, partial=True)


def test_trust_what_is_published_and_the_allan_settings_are_typed():
    trust = {"level": "approximate", "band_misfit": 0.31, "band_misfit_tau_s": 40.0, "band_tolerance": 0.25,
             "discrepancy": 0.1, "limits": {"N": 0.003, "K": None}, "clipped": ["K"]}
    published = {"source": "slope", "reason": "no model follows the curve", "publish": "model", "fit_tau_s": None}
    model = {"terms": {"N": TERM}, "trust": trust, "published": published, "output_filter": [], "distrust": ["K"]}
    document = _doc(imu={"gyro": {"x": {"noise_model": model}}}) | {
        "allan": {"sampling": "index", "robust": True, "publish": "model", "fit_tau_s": [1.0, 100.0], "taus": "octave"}}
    metrics = RunMetrics.from_json(document, partial=True)
    noise = metrics.axis("imu", "gyro", "x").noise_model
    assert noise.trust_level == "approximate" and noise.trust.band_misfit == 0.31 and noise.trust.clipped == ("K",)
    assert noise.published_source == "slope" and noise.published.fit_tau_s is None and not noise.distrusted
    assert noise.adequate is None and noise.fit_quality is None and noise.distrust == ("K",)
    allan = metrics.allan
    assert (allan.sampling == "index" and allan.robust and allan.fit_tau_s == (1.0, 100.0)
            and allan.extra == {"taus": "octave"})
    assert metrics.axes_of("imu", "gyro")["x"].noise_model == noise and metrics.axes_of("imu", "accel") == {}
    assert metrics.to_json() == document


@pytest.mark.parametrize(
    "change, pattern",
    [
        (lambda d: d.pop("format_version"), r"no format_version, but this imuchar reads format 2; rebuild the run"),
        (lambda d: d.update(format_version=99), r"format_version 99, but this imuchar reads format 2"),
        (lambda d: d.update(fleet_lot="A"), r"at the top level: Additional properties are not allowed \('fleet_lot' "
                                            r"was unexpected\).*metrics\.schema\.json"),
        (lambda d: d["devices"]["imu"]["gyro"]["x"].update(arw_deg_rt_hr=TERM | {"value": -0.1}),
         r"\['x'\]\['arw_deg_rt_hr'\]\['value'\]"),
        (lambda d: d["devices"]["imu"]["gyro"]["x"].update(arw_deg_rt_hr=TERM | {"sigma": 1.0}), r"'sigma' was "
                                                                                                 r"unexpected"),
        (lambda d: d["devices"]["imu"]["gyro"]["x"].update(bias_deg_s="0.1"), r"\['bias_deg_s'\]: '0.1' is not of type "
                                                                              r"'number'"),
        (lambda d: d["devices"]["imu"]["gyro"]["x"].update(bias_deg_s=float("nan")), r"\['bias_deg_s'\]: a NaN or "
                                                                                     r"infinite number"),
        (lambda d: d["devices"]["imu"]["gyro"].update(w={}), r"'w' does not match '\^\[xyz\]\$'"),
        (lambda d: d["devices"]["imu"].update(magnetometer={}), r"'magnetometer' was unexpected"),
    ],
    ids=["no-version", "other-version", "unknown-key", "negative-term", "extra-term-field", "string-number", "nan",
         "axis-w", "sensor"],
)
def test_bad_documents_are_refused_with_one_line_naming_the_key(change, pattern):
    document = _doc(imu={"gyro": {"x": {"bias_deg_s": 0.1, "arw_deg_rt_hr": dict(TERM)}}})
    change(document)
    with pytest.raises(ImucharError, match=pattern) as info:
        validate(document, partial=True)
    assert "\n" not in str(info.value)


def test_reading_a_broken_file_names_it(tmp_path):
    path = tmp_path / "metrics.json"
    path.write_text('{"format_version": 1, "sample_rate_hz": NaN}')
    with pytest.raises(ImucharError, match=r"metrics\.json: not valid JSON \(NaN is not JSON\)"):
        read_metrics(path, partial=True)
    path.write_text("{")
    with pytest.raises(ImucharError, match=r"metrics\.json: not valid JSON"):
        read_metrics(path)


# --------------------------------------------------------------------------- built reports (slow)


@pytest.fixture(scope="session")
def built_reports(tmp_path_factory):
    """``make report`` of the default manifest (replica static, real phone, sine and random replicas) into a temporary
    OUT.
    """
    out = tmp_path_factory.mktemp("built") / "reports"
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "-j2", "report", f"OUT={out}"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    return out


@pytest.mark.slow
@pytest.mark.notebook
@pytest.mark.parametrize("run_id", ["replica-static", "samsung-s5-static", "replica-sine", "replica-random"])
def test_every_built_metrics_file_validates_and_round_trips(built_reports, run_id):
    path = built_reports / run_id / "metrics.json"
    document = json.loads(path.read_text())
    metrics = read_metrics(path)
    assert metrics.to_json() == document, "the typed records lose nothing"
    for chapter in metrics.chapters:
        assert metrics.chapters[chapter] == "ok"
        read_metrics(built_reports / run_id / "metrics" / f"{chapter}.json", partial=True)
    if metrics.kind == "static":
        for sensors in metrics.devices.values():
            for axis in sensors["gyro"].values():
                assert axis.term("arw_deg_rt_hr").resolved and axis.term("arw_deg_rt_hr").unit == "deg/√h"
    else:
        assert metrics.segments and metrics.vibration


@pytest.mark.slow
@pytest.mark.notebook
def test_the_replica_static_run_matches_its_golden_snapshot(built_reports):
    got = snapshot(json.loads((built_reports / "replica-static" / "metrics.json").read_text()))
    want = json.loads(GOLDEN.read_text())
    found = differences(got, want)
    assert not found, ("replica-static metrics differ from tests/golden/replica-static.metrics.json (if the change is "
                       "intended, run make golden and commit the file):\n  " + "\n  ".join(found))


def test_the_metrics_check_loads_no_iri_grammar_and_still_rejects_a_bad_file():
    """The optional IRI grammar of jsonschema (1.5 s of import in every chapter's kernel) is skipped; the schema
    check works as before (no schema here names an IRI format).
    """
    code = ("import sys\n"
            "from imuchar_helpers.errors import ImucharError\n"
            "from imuchar_helpers.metrics import FORMAT_VERSION, validate\n"
            "validate({'format_version': FORMAT_VERSION}, partial=True)\n"
            "try:\n"
            "    validate({'format_version': FORMAT_VERSION, 'sample_rate_hz': 'fast'}, partial=True)\n"
            "except ImucharError as exc:\n"
            "    print('rejected:', exc)\n"
            "print('grammar loaded:', sys.modules.get('rfc3987_syntax') is not None)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert "rejected: metrics.json: at ['sample_rate_hz']: 'fast' is not of type" in result.stdout
    assert "grammar loaded: False" in result.stdout
