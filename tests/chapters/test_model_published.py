"""One model everywhere: chapter 5 simulates the model chapter 2 published, and its gyroparams table is the export's.

Run on the real records through the chapters' helpers, as the notebooks call them: chapter 2's analysis, metrics and
MATLAB export, then chapter 5's measured set, tables and simulation.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import pytest

from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.chapters import model as mr
from imuchar_helpers.chapters import model_views as mv
from imuchar_helpers.io.datasheets import load_datasheet
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run

from conftest import ROOT
from helpers import ADIS16405_LAYOUT


def _chapters(run, device: str, datasheets: dict) -> SimpleNamespace:
    """Chapter 2 on the gyro (analysis, metrics, ``<device>_gyroparams.m``), then chapter 5 on its metrics."""
    cleaning = ar.clean_run(run, robust=False)
    analysis = ar.analyse_sensor(run.time_s, run.values(device, "gyro"), device=device, sensor="gyro", taus="dense",
                                 outliers=cleaning.sensor_reports(device, "gyro"))
    analyses = {(device, "gyro"): analysis}
    metrics = ar.sensor_metrics(analyses) | {"allan": {"sampling": "index", "taus": "dense", "robust": False}}
    sheet = load_datasheet(datasheets[device]) if device in datasheets else None
    files = ar.device_exports("test", device, analyses, constant_bias={"gyro": run.values(device, "gyro").mean(axis=0)},
                              datasheet=sheet)
    ctx = SimpleNamespace(data=run, run=SimpleNamespace(datasheets=datasheets))
    model = mr.analyse_model(ctx, mr.chapter_settings(run, device, 0.0, 0.0, 2015, "fit"), metrics)
    return SimpleNamespace(metrics=metrics, m_file=files[f"exports/{device}_gyroparams.m"], model=model)


def _m_values(text: str) -> dict:
    """``'Name', value`` pairs of a gyroparams script, as float lists."""
    out = {}
    for name, value in re.findall(r"'(\w+)', (\[[^\]]*\]|[-+\w.]+)", text):
        numbers = value.strip("[]").replace(";", " ").split()
        out[name] = [math.inf if v == "Inf" else float(v) for v in numbers]
    return out


@pytest.fixture(scope="module")
def phone():
    run = read_run(ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz",
                   load_layout(ROOT / "data/layouts/samsung_s5.toml"))
    return _chapters(run, "phone", {})


@pytest.fixture(scope="module")
def adis(tmp_path_factory):
    from conftest import SHARED_DATA

    path = SHARED_DATA / "adis16405_replicates/adis16405_imu2_100Hz.csv.gz"
    if not path.is_file():
        pytest.skip(f"reference data not found at {path}")
    layout = tmp_path_factory.mktemp("adis") / "adis.toml"
    layout.write_text(ADIS16405_LAYOUT)
    return _chapters(read_run(path, load_layout(layout)), "adis",
                     {"adis": str(ROOT / "data/datasheets/adis16405.toml")})


def _printed(value: float) -> str:
    """A number as the chapter's tables print it (:func:`model_views.styled`: four significant digits)."""
    return "inf" if math.isinf(value) else f"{value:.4g}"


@pytest.mark.parametrize("record", ["phone", "adis"])
@pytest.mark.slow
def test_the_gyroparams_table_is_the_export(record, request):
    done = request.getfixturevalue(record)
    exported = _m_values(done.m_file)
    table = mv.gyroparams_table(done.model.models)
    measured = table.xs("measured", level="source")
    for name in ("NoiseDensity", "BiasInstability", "RandomWalk", "ConstantBias", "Resolution", "MeasurementRange"):
        row = measured.xs(name, level="property").iloc[0]
        want = exported[name] * (3 if len(exported[name]) == 1 else 1)
        assert [_printed(row[a]) for a in "xyz"] == [_printed(v) for v in want], name
    if record == "phone":  # what gyroparams cannot carry is named in the file, and simulated by chapter 5
        assert "Not carried by gyroparams (no such property): y Gauss-Markov 1 (sigma" in done.m_file
    if record == "adis":  # the LSB and the bound on K the issue found missing: 8.7e-4 rad/s and K > 0
        assert _printed(measured.xs("Resolution", level="property").iloc[0]["x"]) == "0.0008727"
        assert (measured.xs("RandomWalk", level="property").iloc[0] > 0).all()


@pytest.mark.parametrize("record", ["phone", "adis"])
@pytest.mark.slow
def test_the_measured_simulation_is_the_published_model(record, request):
    done = request.getfixturevalue(record)
    (model,) = done.model.models
    params = model.params["measured"]
    gyro = done.metrics["devices"][model.device]["gyro"]
    for i, axis in enumerate(model.axes):
        for key in mr.MODEL_TERMS:
            value = gyro[axis][key]["value"]
            assert getattr(params, key)[i] == (0.0 if value is None else pytest.approx(value, rel=1e-12)), (axis, key)
        published_gm = [(g["sigma"], g["tau_c_s"]) for g in gyro[axis]["noise_model"]["gauss_markov"]]
        assert list(params.gauss_markov[i]) == published_gm
        if gyro[axis]["rrw_deg_hr_rt_hr"]["value"] is None:  # left out, and said so
            assert any(t.startswith(f"{axis} RRW (K)") for t in model.left_out)
    # the simulated curve stays within the stated band of the published model's (Gauss-Markov included)
    rows = mr.published_agreement(done.model.models, done.model.simulations)
    assert len(rows) == len(model.axes)
    for row in rows:
        assert row["inside_band"] >= 0.85 * row["points"], row
        # one simulated record: its octave points above the fitted range's lower edge (12.8 s on the phone) carry
        # few degrees of freedom, so a median error of several percent is sampling, not a missing term
        assert row["median_rel_error"] < 0.08, row
    assert done.model.metrics()["model"][model.device]["published_agreement"].keys() == set(model.axes)


def test_the_phone_gauss_markov_term_is_simulated_and_needed(phone):
    (model,) = phone.model.models
    params = model.params["measured"]
    y = model.axes.index("y")
    assert len(params.gauss_markov[1]) == 1  # the phone's y axis publishes N + K + one Gauss-Markov process
    table = mv.published_model_table(phone.model.models)
    assert "Gauss-Markov 1 τc" in table.loc[("phone", "y")].index.get_level_values("term")
    # the same record without it, as the chapter used to simulate: the published model's curve leaves the band
    settings = phone.model.settings
    bare = mr.simulate_and_recover(params.switched_off("gauss_markov"), settings.duration_s, settings.fs_hz, seed=7,
                                   device="phone", source="measured", axes=model.axes)
    with_gm = mr.published_agreement([model], {"phone": {"measured": phone.model.simulations["phone"]["measured"]}})[y]
    without = mr.published_agreement([model], {"phone": {"measured": bare}})[y]
    assert without["inside_band"] < with_gm["inside_band"]
    assert without["median_rel_error"] > 4 * with_gm["median_rel_error"], (without, with_gm)


@pytest.mark.notebook
def test_the_notebooks_carry_one_model_on_the_real_phone_record(phone_chapters):
    """Chapters 2 and 5 built as `make report` builds them: chapter 5's saved gyroparams table is chapter 2's .m
    file.
    """
    import json

    import pandas as pd

    folder = phone_chapters("02_allan_variance", "05_gyro_model")  # one execution of each per session
    exported = _m_values((folder / "exports" / "phone_gyroparams.m").read_text())
    table = pd.read_csv(folder / "tables" / "05_gyro_model_gyroparams.csv")
    measured = table[table["source"] == "measured"].set_index("property")
    for name in ("NoiseDensity", "BiasInstability", "RandomWalk", "ConstantBias", "Resolution", "MeasurementRange"):
        want = exported[name] * (3 if len(exported[name]) == 1 else 1)
        assert [_printed(float(measured.loc[name, a])) for a in "xyz"] == [_printed(v) for v in want], name
    model = json.loads((folder / "metrics" / "05_gyro_model.json").read_text())["model"]["phone"]
    assert model["input"]["measured"]["gauss_markov"][1], "the y axis's Gauss-Markov process is simulated"
    for axis, row in model["published_agreement"].items():
        assert row["inside_band"] >= 0.85 * row["points"], (axis, row)
    terms = pd.read_csv(folder / "tables" / "05_gyro_model_published_model.csv")
    assert (terms["status"] != "simulated").any() and terms["status"].str.contains("upper bound").any()
