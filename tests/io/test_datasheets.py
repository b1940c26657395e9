"""Tests for imuchar_helpers.io.datasheets: the shipped files, optional keys, and every error path."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.datasheets import SCHEMA, Datasheet, load_datasheet

DATASHEETS = Path(__file__).resolve().parents[2] / "data" / "datasheets"

MINIMAL = """
[device]
name = "test"
model = "Test IMU"
source = "unit test"

[gyro]
arw_deg_rt_hr = 0.3
bias_instability_deg_hr = 4.5
range_deg_s = 250
"""


def write(tmp_path, text: str, name: str = "sheet.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ----------------------------------------------------------------- shipped files


def test_epson_values_are_the_thesis_datasheet_column():
    sheet = load_datasheet(DATASHEETS / "epson.toml")
    assert sheet.name == "epson"
    assert sheet.gyro_arw_deg_rt_hr == 0.2  # thesis Table 2, datasheet column
    assert sheet.gyro_bias_instability_deg_hr == 6.0
    assert sheet.gyro_range_deg_s == 150.0
    assert sheet.is_assumption("gyro.range_deg_s")  # not a thesis value, so it must be labelled
    assert not sheet.is_assumption("gyro.arw_deg_rt_hr")
    assert sheet.gyro_resolution_deg_s is None and sheet.gyro_rrw_deg_hr_rt_hr is None
    assert sheet.accel_vrw_m_s_rt_hr is None and sheet.accel_bias_instability_mg is None


def test_sbg_values_are_the_thesis_datasheet_column():
    sheet = load_datasheet(DATASHEETS / "sbg_ellipse.toml")
    assert sheet.name == "sbg"
    assert sheet.gyro_arw_deg_rt_hr == 0.16
    assert sheet.gyro_bias_instability_deg_hr == 8.0
    assert sheet.is_assumption("gyro.range_deg_s")
    assert sheet.gyro_natural_frequency_hz is None and sheet.gyro_damping is None


@pytest.mark.parametrize("name", ["epson.toml", "sbg_ellipse.toml"])
def test_every_non_thesis_value_in_shipped_files_is_labelled(name):
    # the thesis quotes only ARW and bias instability; anything else needs an [assumptions] entry
    sheet = load_datasheet(DATASHEETS / name)
    quoted = {"gyro_arw_deg_rt_hr", "gyro_bias_instability_deg_hr"}
    for key, value in sheet.to_dict().items():
        if key.startswith(("gyro_", "accel_")) and value is not None and key not in quoted:
            table, field = key.split("_", 1)
            assert sheet.is_assumption(f"{table}.{field}"), f"{name}: {key} is neither a thesis value nor an assumption"


# ----------------------------------------------------------------- optional keys


def test_minimal_file_gives_none_for_every_optional_value(tmp_path):
    sheet = load_datasheet(write(tmp_path, MINIMAL))
    assert isinstance(sheet, Datasheet)
    assert (sheet.gyro_arw_deg_rt_hr, sheet.gyro_bias_instability_deg_hr, sheet.gyro_range_deg_s) == (0.3, 4.5, 250.0)
    assert isinstance(sheet.gyro_range_deg_s, float)  # TOML integer 250 becomes a float
    for name in ("gyro_rrw_deg_hr_rt_hr", "gyro_resolution_deg_s", "gyro_natural_frequency_hz", "gyro_damping",
                 "accel_vrw_m_s_rt_hr", "accel_bias_instability_mg"):
        assert getattr(sheet, name) is None, name
    assert sheet.assumptions == ()


def test_all_optional_keys_are_read(tmp_path):
    text = MINIMAL + """rrw_deg_hr_rt_hr = 1.5
resolution_deg_s = 0.005
natural_frequency_hz = 30.0
damping = 0.6

[accel]
vrw_m_s_rt_hr = 0.04
bias_instability_mg = 0.1

[assumptions]
"gyro.damping" = "picked for the test"
"""
    sheet = load_datasheet(write(tmp_path, text))
    assert sheet.gyro_rrw_deg_hr_rt_hr == 1.5
    assert sheet.gyro_resolution_deg_s == 0.005
    assert (sheet.gyro_natural_frequency_hz, sheet.gyro_damping) == (30.0, 0.6)
    assert (sheet.accel_vrw_m_s_rt_hr, sheet.accel_bias_instability_mg) == (0.04, 0.1)
    assert sheet.assumptions == (("gyro.damping", "picked for the test"),)


def test_to_dict_is_plain_json(tmp_path):
    sheet = load_datasheet(DATASHEETS / "epson.toml")
    data = json.loads(json.dumps(sheet.to_dict()))
    assert data["gyro_arw_deg_rt_hr"] == 0.2
    assert data["gyro_resolution_deg_s"] is None
    assert "gyro.range_deg_s" in data["assumptions"]


# ----------------------------------------------------------------- errors


def test_misspelt_key_suggests_the_right_one(tmp_path):
    path = write(tmp_path, MINIMAL.replace("bias_instability_deg_hr", "bias_instabilty_deg_hr"))
    with pytest.raises(ImucharError) as info:
        load_datasheet(path)
    message = str(info.value)
    assert str(path) in message
    assert "'bias_instabilty_deg_hr'" in message
    assert "did you mean 'bias_instability_deg_hr'" in message
    assert "\n" not in message


def test_misspelt_table_suggests_the_right_one(tmp_path):
    path = write(tmp_path, MINIMAL + "\n[acel]\nvrw_m_s_rt_hr = 0.1\n")
    with pytest.raises(ImucharError, match=r"unknown key 'acel' in the datasheet's top level; did you mean 'accel'"):
        load_datasheet(path)


def test_misspelt_optional_key_is_not_silently_dropped(tmp_path):
    path = write(tmp_path, MINIMAL + "resolution_deg = 0.01\n")
    with pytest.raises(ImucharError, match="did you mean 'resolution_deg_s'"):
        load_datasheet(path)


def test_unrelated_key_lists_the_valid_ones(tmp_path):
    path = write(tmp_path, MINIMAL + "colour = 3.0\n")
    with pytest.raises(ImucharError, match="unknown key 'colour' in \\[gyro\\]; valid keys are arw_deg_rt_hr, "):
        load_datasheet(path)


def test_range_is_optional(tmp_path):
    sheet = load_datasheet(write(tmp_path, MINIMAL.replace("range_deg_s = 250\n", "")))
    assert sheet.gyro_range_deg_s is None and sheet.gyro_arw_deg_rt_hr == 0.3


def test_missing_required_quantity(tmp_path):
    path = write(tmp_path, MINIMAL.replace("bias_instability_deg_hr = 4.5\n", ""))
    with pytest.raises(ImucharError, match=r"\[gyro\] needs its bias .*in_run_bias_stability_deg_hr"):
        load_datasheet(path)


def test_missing_required_table(tmp_path):
    path = write(tmp_path, MINIMAL.split("[gyro]")[0])
    with pytest.raises(ImucharError, match=r"missing table \[gyro\]"):
        load_datasheet(path)


@pytest.mark.parametrize(
    "replacement, pattern",
    [
        ('arw_deg_rt_hr = "0.3"', "must be a number"),
        ("arw_deg_rt_hr = true", "must be a number"),
        ("arw_deg_rt_hr = -0.3", "zero or positive"),
        ("arw_deg_rt_hr = nan", "must be finite"),
    ],
)
def test_bad_values(tmp_path, replacement, pattern):
    path = write(tmp_path, MINIMAL.replace("arw_deg_rt_hr = 0.3", replacement))
    with pytest.raises(ImucharError, match=pattern):
        load_datasheet(path)


def test_zero_range_is_refused(tmp_path):
    path = write(tmp_path, MINIMAL.replace("range_deg_s = 250", "range_deg_s = 0"))
    with pytest.raises(ImucharError, match="must be positive"):
        load_datasheet(path)


def test_damping_without_frequency(tmp_path):
    path = write(tmp_path, MINIMAL + "damping = 0.7\n")
    with pytest.raises(ImucharError, match="damping given without natural_frequency_hz"):
        load_datasheet(path)


def test_assumption_naming_an_absent_value(tmp_path):
    path = write(tmp_path, MINIMAL + '\n[assumptions]\n"gyro.rrw_deg_hr_rt_hr" = "a guess"\n')
    with pytest.raises(ImucharError, match=r"unknown key .gyro.rrw_deg_hr_rt_hr. in \[assumptions\] \(each key names a "
                                           r"value of this file\)"):
        load_datasheet(path)


def test_invalid_toml_names_the_file(tmp_path):
    path = write(tmp_path, MINIMAL + "range_deg_s 250\n")
    with pytest.raises(ImucharError, match="not valid TOML") as info:
        load_datasheet(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ImucharError, match="datasheet file not found"):
        load_datasheet(tmp_path / "nope.toml")


def test_schema_requires_the_brief_keys():
    assert SCHEMA["device"] == {"name": True, "model": True, "source": True}
    # one-of groups, checked by the loader
    assert not any(SCHEMA["gyro"].values()) and not any(SCHEMA["accel"].values())


# ----------------------------------------------------------------- vendor conventions

HEAD = '[device]\nname = "t"\nmodel = "T"\nsource = "unit test"\n'


GYRO_OK = "[gyro]\narw_deg_rt_hr = 1.0\nbias_instability_deg_hr = 1.0\n"


@pytest.mark.parametrize("sensor, text, white, bias", [
    ("gyro", "arw_deg_rt_hr = 2.0\nbias_instability_deg_hr = 10.0", 2.0, 10.0),
    # noise density D in deg/s/√Hz is N in deg/√s: ARW = 60·D
    ("gyro", "noise_density_deg_s_rt_hz = 0.05\nbias_instability_deg_s = 0.001", 3.0, 3.6),
    ("gyro", "noise_density_mdps_rt_hz = 5.0\nin_run_bias_stability_deg_hr = 6.643", 0.3, 10.0),
    # the ADI/ST/Bosch in-run bias stability is the Allan floor: B = floor / 0.6643
    ("gyro", "arw_deg_rt_hr = 1.0\nin_run_bias_stability_deg_s = 0.007", 1.0, 25.2 / 0.664282),
    ("accel", "vrw_m_s_rt_hr = 0.2\nbias_instability_mg = 0.2", 0.2, 0.2),
    ("accel", "noise_density_ug_rt_hz = 100.0\nin_run_bias_stability_ug = 66.4282", 60 * 100e-6 * 9.80665, 0.1),
    ("accel", "noise_density_m_s2_rt_hz = 0.001\nbias_instability_m_s2 = 0.00980665", 0.06, 1.0),
    ("accel", "vrw_m_s_rt_hr = 0.2\nin_run_bias_stability_mg = 0.2", 0.2, 0.2 / 0.664282),
])
def test_vendor_conventions_convert(tmp_path, sensor, text, white, bias):
    """Gyro: ARW deg/√h and B deg/h; accelerometer: VRW m/s/√h and B mg, whatever the file's convention."""
    body = f"[gyro]\n{text}\n" if sensor == "gyro" else f"{GYRO_OK}[accel]\n{text}\n"
    sheet = load_datasheet(write(tmp_path, HEAD + body))
    white_field, bias_field = (("gyro_arw_deg_rt_hr", "gyro_bias_instability_deg_hr") if sensor == "gyro"
                               else ("accel_vrw_m_s_rt_hr", "accel_bias_instability_mg"))
    assert getattr(sheet, white_field) == pytest.approx(white, rel=1e-4)
    assert getattr(sheet, bias_field) == pytest.approx(bias, rel=1e-4)
    assert sheet.written(bias_field).split(" = ")[0] in text
    if sensor == "accel":
        assert sheet.accel_bias_instability_m_s2 == pytest.approx(bias * 9.80665e-3, rel=1e-4)


def test_two_conventions_for_one_quantity_are_refused(tmp_path):
    path = write(tmp_path, HEAD + "[gyro]\narw_deg_rt_hr = 1.0\nnoise_density_deg_s_rt_hz = "
                                  "0.02\nbias_instability_deg_hr = 1.0\n")
    with pytest.raises(ImucharError, match="arw_deg_rt_hr and noise_density_deg_s_rt_hz, two conventions"):
        load_datasheet(path)


def test_adis16405_is_read_in_the_vendor_convention():
    """The shipped ADIS16405 file: in-run bias stability 0.007 deg/s is the Allan floor, so B = 25.2 / 0.6643 deg/h."""
    sheet = load_datasheet(DATASHEETS / "adis16405.toml")
    assert sheet.gyro_arw_deg_rt_hr == 2.0 and sheet.accel_vrw_m_s_rt_hr == 0.2
    assert sheet.gyro_bias_instability_deg_hr == pytest.approx(37.93, rel=1e-3)
    assert sheet.accel_bias_instability_mg == pytest.approx(0.301, rel=1e-3)
    assert (sheet.accel_resolution_mg, sheet.accel_range_g, sheet.gyro_resolution_deg_s) == (3.33, 18.0, 0.05)
    assert "Rev." in sheet.source
