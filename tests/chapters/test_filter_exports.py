"""The filter exports as written: every program's file, best fit and overbound, and the chapter's table agreeing with
them.
"""

from __future__ import annotations

import math
import re
import runpy

import numpy as np
import pytest
import yaml

from imuchar_helpers.analysis.filter_conventions import PROGRAMS
from imuchar_helpers.analysis.filter_simulation import fit_terms, simulate_noise
from imuchar_helpers.analysis.noise import flicker_noise, white_noise
from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.chapters import filter_exports as fx

FS = 50.0
RAD = math.pi / 180.0


def _analyses(n=90_000, seed=4, sensors=("gyro", "accel"), axes=("x", "y", "z")):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    out = {}
    if "gyro" in sensors:
        gyro = np.column_stack([white_noise(n, FS, 0.3 / 60, rng=rng) + flicker_noise(n, FS, 8 / 3600,
                                                                                      rng=rng) for _ in axes])
        out[("imu", "gyro")] = ar.analyse_sensor(t, gyro, device="imu", sensor="gyro", axes=axes, taus="octave")
    if "accel" in sensors:
        accel = np.column_stack([white_noise(n, FS, 1e-3, rng=rng) for _ in axes])
        out[("imu", "accel")] = ar.analyse_sensor(t, accel, device="imu", sensor="accel", axes=axes, taus="octave")
    return out


@pytest.fixture(scope="module")
def both():
    analyses = _analyses()
    bias = {"gyro": np.zeros(3), "accel": np.array([0.0, 0.0, 9.80665])}
    return analyses, ar.device_exports("bench-1", "imu", analyses, constant_bias=bias)


def _value(text: str, name: str) -> str:
    """The printed value of field ``name`` in any of the export syntaxes (YAML, Python, MATLAB, PX4 tabs, ArduPilot
    commas).
    """
    pattern = rf"(?m)^\s*(?:1\t1\t)?{re.escape(name)}(?:\s*[:=,]\s*|\t)\[?\s*([-+0-9.eE]+)"
    found = re.findall(pattern, text)
    assert found, f"{name} not found"
    return found[0]


@pytest.mark.slow
def test_every_program_is_written_in_both_variants(both):
    _, files = both
    for program, (name, _) in fx.FILES.items():
        stem, ext = name.rsplit(".", 1)
        for suffix in ("", "_overbound"):
            text = files[f"exports/imu_{stem}{suffix}.{ext}"]
            assert text.isascii()
            assert "Run: bench-1." in text and "Model: the selected noise model" in text and "Fit: gyro:" in text
            assert "Convention (read in the program's own documentation and source)" in text
    assert "Inflation over the best fit" in files["exports/imu_vins_overbound.yaml"]
    assert "Inflation over the best fit" not in files["exports/imu_vins.yaml"]
    # the gyro's flicker floor is said beside every random-walk field, never written into one
    for path, field in (("vins", "gyr_w"), ("px4", "EKF2_GYR_B_NOISE"), ("orbslam3", "IMU.GyroWalk")):
        text = files[f"exports/imu_{path}.{'params' if path == 'px4' else 'yaml'}"]
        line = next(line for line in text.splitlines() if field in line and "flicker floor" in line)
        assert "is not a random walk and is not in this field" in line
    assert re.search(r"gbstd: .*rule [12]:", files["exports/imu_kfgins.yaml"])


def test_a_sensor_without_white_noise_is_left_out_with_the_reason(both):
    analyses, _ = both
    import dataclasses

    from imuchar_helpers.terms import Term

    accel = analyses[("imu", "accel")]
    broken = tuple(
        dataclasses.replace(t, terms={**t.terms, "N": Term(None, None, None, t["N"].unit, "test", "no white noise")})
        for t in accel.selected)
    accel = dataclasses.replace(accel, selected=broken)
    files = fx.device_filter_exports("imu", analyses[("imu", "gyro")], accel, headers={"best": ["Run: r."],
                                                                                       "overbound": ["Run: r."]})
    assert "LEFT OUT: imu accel left out of the filter exports" in files["exports/imu_vins.yaml"]
    assert "acc_n: (no value" in files["exports/imu_vins.yaml"] and "gyr_n: " in files["exports/imu_vins.yaml"]
    assert "LEFT OUT" not in files["exports/imu_vins_overbound.yaml"]  # the overbound still has the accelerometer's N


def test_the_files_load_in_their_own_syntax(both):
    _, files = both
    openvins = yaml.safe_load(files["exports/imu_kalibr_imu_chain.yaml"].split("\n", 1)[1])
    assert set(openvins["imu0"]) >= {"T_i_b", "accelerometer_noise_density", "gyroscope_random_walk", "update_rate",
                                     "rostopic"}
    assert files["exports/imu_kalibr_imu_chain.yaml"].startswith("%YAML:1.0")
    vins = yaml.safe_load(files["exports/imu_vins.yaml"])
    assert set(vins) == {"acc_n", "gyr_n", "acc_w", "gyr_w"}
    assert set(yaml.safe_load(files["exports/imu_orbslam3.yaml"])) >= {"IMU.NoiseGyro", "IMU.AccWalk", "IMU.Frequency"}
    okvis = yaml.safe_load(files["exports/imu_okvis.yaml"])["imu_parameters"]
    assert {"sigma_g_c", "sigma_a_c", "sigma_gw_c", "sigma_aw_c"} <= set(okvis) and "g_max" not in okvis  # no datasheet
    ros = yaml.safe_load(files["exports/imu_ros_imu_covariance.yaml"])
    assert len(ros["angular_velocity_covariance"]) == 9 and ros["angular_velocity_covariance"][1] == 0.0
    kfgins = yaml.safe_load(files["exports/imu_kfgins.yaml"])["imunoise"]
    assert len(kfgins["arw"]) == 3 and "corrtime" in kfgins
    px4 = [line.split("\t") for line in files["exports/imu_px4.params"].splitlines() if not line.startswith("#")]
    assert {row[2] for row in px4} == {"EKF2_GYR_NOISE", "EKF2_ACC_NOISE", "EKF2_GYR_B_NOISE", "EKF2_ACC_B_NOISE"}
    assert all(row[:2] == ["1", "1"] and row[4] == "9" for row in px4)
    ardu = dict(line.split(",") for line in files["exports/imu_ardupilot.param"].splitlines()
                if not line.startswith("#"))
    assert set(ardu) == {"EK3_GYRO_P_NSE", "EK3_ACC_P_NSE", "EK3_GBIAS_P_NSE", "EK3_ABIAS_P_NSE"}


def test_gtsam_snippet_runs_and_holds_continuous_covariances(both, tmp_path):
    analyses, files = both
    path = tmp_path / "imu_gtsam.py"
    path.write_text(files["exports/imu_gtsam.py"])
    numbers = runpy.run_path(str(path))
    worst_n = max(t["N"].value for t in analyses[("imu", "gyro")].selected) * RAD  # deg/√s -> rad/√s
    assert numbers["gyroscopeCovariance"] == pytest.approx(worst_n**2, rel=1e-5)
    assert callable(numbers["make_params"])


def test_the_chapter_table_agrees_with_the_files_to_the_printed_digits(both):
    analyses, files = both
    table = fx.estimator_table(analyses)
    assert set(table["program"]) == set(PROGRAMS.values())
    checked = 0
    for row in table.to_dict("records"):
        for column, suffix in (("best fit", ""), ("overbound", "_overbound")):
            printed, field = row[column], row["field"]
            path = "exports/" + row["file"].replace("[_overbound]", suffix)
            if printed == "—":
                assert f"{field}: (no value" in files[path] or f"{field} not written" in files[path], (path, field)
                continue
            if field in ("update_rate", "SampleRate"):
                assert float(_value(files[path], field)) == pytest.approx(float(printed))
            else:
                assert _value(files[path], field) == printed, (path, field)
            checked += 1
    assert checked >= 80


def test_the_exported_px4_values_round_trip_to_the_published_model(both):
    """The file, not only the convention: PX4's numbers, simulated as EKF2 reads them, give back the published N."""
    analyses, files = both
    text = files["exports/imu_px4.params"]
    sigma = float(_value(text, "EKF2_GYR_NOISE"))
    rate = float(re.search(r"rate over one filter step at ([0-9.]+) Hz", text).group(1))
    x = simulate_noise(2**18, rate, np.random.default_rng(2), white_std=sigma)
    n, _, _ = fit_terms(x, rate)
    worst_n = max(t["N"].value for t in analyses[("imu", "gyro")].selected) * RAD
    assert n == pytest.approx(worst_n, rel=0.05)


def test_filter_rate_changes_the_discrete_fields_only(both):
    analyses, _ = both
    base = fx.device_fields(analyses[("imu", "gyro")], analyses[("imu", "accel")])
    fast = fx.device_fields(analyses[("imu", "gyro")], analyses[("imu", "accel")], filter_rate_hz=200.0)
    value = {(p, f.name): f.value for p, fields in base.items() for f in fields}
    faster = {(p, f.name): f.value for p, fields in fast.items() for f in fields}
    assert faster[("kalibr", "gyroscope_noise_density")] == value[("kalibr", "gyroscope_noise_density")]
    assert faster[("vins", "gyr_n")] == pytest.approx(value[("vins", "gyr_n")] * 2.0)  # √(200/50)
    assert faster[("ros", "angular_velocity_covariance")] == pytest.approx(
        value[("ros", "angular_velocity_covariance")] * 4.0)
    # without the option the autopilots keep their own step where the sensor is faster, else the sensor's rate
    assert next(f.rate_hz for f in base["px4"]) == FS and next(f.rate_hz for f in base["ardupilot"]) == FS
    files = fx.device_filter_exports("imu", analyses[("imu", "gyro")], analyses[("imu", "accel")],
                                     headers={"best": ["Run: r."], "overbound": ["Run: r."]}, filter_rate_hz=200.0)
    assert "not the sensor's 50 Hz" in files["exports/imu_vins.yaml"]
    assert "the rate field is the manifest's filter_rate_hz" in files["exports/imu_orbslam3.yaml"]
    assert "IMU.Frequency: 2.000000e+02" in files["exports/imu_orbslam3.yaml"]


@pytest.mark.slow
def test_single_sensor_and_single_axis_runs_write_what_applies_and_say_what_is_missing():
    analyses = _analyses(sensors=("gyro",), axes=("z",))
    files = ar.device_exports("fog", "imu", analyses, constant_bias={"gyro": [0.0]})
    vins = files["exports/imu_vins.yaml"]
    assert "MISSING: no accelerometer terms for this device" in vins
    assert "AXES: the gyro was measured on axis z only" in files["exports/imu_ros_imu_covariance.yaml"]
    assert set(yaml.safe_load(vins)) == {"gyr_n", "gyr_w"} and "# acc_n: (no value: missing" in vins
    assert "1\t1\tEKF2_ACC_NOISE" not in files["exports/imu_px4.params"]
    table = fx.estimator_table(analyses)
    assert (table.loc[table["field"] == "EKF2_ACC_NOISE", "best fit"] == "—").all()
    assert "axis" not in fx.filter_exports_summary(table) and "cannot be filled" in fx.filter_exports_summary(table)


def test_notes_cover_every_program_and_say_which_variant_to_use():
    text = fx.notes_markdown()
    assert all(PROGRAMS[p] in text for p in PROGRAMS)
    assert "**Best fit**" in text and "**Overbound**" in text and "filter_rate_hz" in text


def test_okvis_saturation_comes_from_the_datasheet(both):
    from types import SimpleNamespace

    analyses, _ = both
    sheet = SimpleNamespace(gyro_range_deg_s=450.0, accel_range_g=18.0, name="bench", path=None)
    files = fx.device_filter_exports("imu", analyses[("imu", "gyro")], analyses[("imu", "accel")],
                                     headers={"best": ["Run: r."], "overbound": ["Run: r."]}, datasheet=sheet)
    okvis = yaml.safe_load(files["exports/imu_okvis.yaml"])["imu_parameters"]
    assert okvis["g_max"] == pytest.approx(450.0 * RAD, rel=1e-6)
    assert okvis["a_max"] == pytest.approx(18.0 * 9.80665, rel=1e-6)
