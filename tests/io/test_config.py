"""Layouts and manifests: misspelt keys are named with the closest valid one; bad values say what to use."""

from __future__ import annotations

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import load_manifest

from conftest import ROOT

GOOD_RUN = 'id = "a"\ncsv = "a.csv"\nlayout = "l.toml"\nkind = "static"\n'


def _raises(loader, path, pattern):
    with pytest.raises(ImucharError, match=pattern) as info:
        loader(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ('[layout]\nheader = false\n[time]\ncolum = 1\nunit = "ms"\n', r"unknown key 'colum' in \[time\]; did you mean "
                                                                       r"'column'\?"),
        ('[layout]\nsampel_rate_hz = 20\n', r"unknown key 'sampel_rate_hz' in \[layout\]; did you mean "
                                            r"'sample_rate_hz'\?"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [1, 2, 3, 4]\nunit = "deg/s"\n',
         r"one to three columns"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = []\nunit = "deg/s"\n', r"one to three columns "
                                                                                              r".* not 0"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [2, 2, 2]\nunit = "deg/s"\n',
         r"column 2 is mapped twice"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [2]\naxes = ["x", "y"]\nunit = "deg/s"\n',
         r"1 column\(s\) but 2 axes"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [2]\naxes = ["roll"]\nunit = "deg/s"\n',
         r"axis 'roll' is not an axis name"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [2, 3]\naxes = ["z", "z"]\nunit = "deg/s"\n',
         r"names an axis twice"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [2]\naxis = ["z"]\nunit = "deg/s"\n',
         r"unknown key 'axis' .* did you mean 'axes'\?"),
        ('[time]\ncolumn = 1\nunit = "ms"\n[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "rpm"\n', r"unit 'rpm' .* use "
                                                                                                   r"one of deg/s, "
                                                                                                   r"rad/s"),
        ('[time]\ncolumn = 1\nunit = "minutes"\n[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "deg/s"\n',
         r"time unit 'minutes'"),
        ('[time]\ncolumn = 0\nunit = "s"\n[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "deg/s"\n', r"1-based"),
        ('[devices.d.gyro]\ncolumns = [1, 2, 3]\nunit = "deg/s"\n', r"neither a \[time\] column nor"),
        ('[layout]\nsample_rate_hz = 1\n[devices.d.gyroscope]\ncolumns = [1, 2, 3]\n', r"unknown key 'gyroscope' .* "
                                                                                       r"did you mean 'gyro'\?"),
        ('[layout\n', r"not valid TOML"),
    ],
)
def test_layout_errors(tmp_path, text, pattern):
    path = tmp_path / "layout.toml"
    path.write_text(text)
    _raises(load_layout, path, pattern)


@pytest.mark.parametrize(
    "text, pattern",
    [
        (f"[[runs]]\n{GOOD_RUN}[[runs]]\n{GOOD_RUN}", r"run id 'a' is used by runs 1 and 2"),
        (f"[[runs]]\n{GOOD_RUN}lyout = 'x'\n", r"unknown key 'lyout' .* did you mean 'layout'\?"),
        ('[[runs]]\nid = "a"\ncsv = "a.csv"\nlayout = "l.toml"\nkind = "vibe"\n', r"kind 'vibe'; use one of static, "
                                                                                  r"sine, random"),
        ('[[runs]]\nid = "a b"\ncsv = "a.csv"\nlayout = "l.toml"\nkind = "static"\n', r"run id .a b. is not allowed; "
                                                                                      r"use ASCII letters"),
        ('[[runs]]\nid = "a"\nlayout = "l.toml"\nkind = "static"\n', r"needs the key 'csv'"),
        ("[[run]]\n", r"unknown key 'run' .* did you mean 'runs'\?"),
        (f"[[runs]]\n{GOOD_RUN.replace('static', 'sine')}levels = ['a', 'b']\nlevels_grms = [0.1]\n",
         r"2 levels but 1 levels_grms"),
        # a key the run's kind does not use is an error naming it, never dropped
        (f"[[runs]]\n{GOOD_RUN}segments = [{{label = 'still', start_s = 7.0, end_s = 68.0}}]\n",
         r"'a' is a static run, but 'segments' is a key of sine and random runs.*use still = \[\[start_s, end_s\]"),
        (f"[[runs]]\n{GOOD_RUN}vibration_axis = 'z'\n", r"static run, but 'vibration_axis' is a key of sine and random "
                                                        r"runs"),
        (f"[[runs]]\n{GOOD_RUN.replace('static', 'random')}still = 'auto'\n", r"random run, but 'still' is a key of "
                                                                              r"static runs"),
        (f"[[runs]]\n{GOOD_RUN}still = 'some'\n", r"'still' in run 'a' is 'some'; use still = \"auto\""),
        (f"[[runs]]\n{GOOD_RUN}still = [[10, 5]]\n", r"span 1 of 'still' in run 'a' is \[10, 5\]"),
        (f"[[runs]]\n{GOOD_RUN}still = [[0, 5], [4, 9]]\n", r"spans \[0, 5\] and \[4, 9\] of run 'a' overlap"),
        (f"[[runs]]\n{GOOD_RUN}still = [7, 68]\n", r"span 1 of 'still' in run 'a' must be \[start_s, end_s\]"),
        (f"[[runs]]\n{GOOD_RUN}stillness = {{ gyro_sprd_deg_s = 1 }}\n", r"unknown key 'gyro_sprd_deg_s' .*did you "
                                                                         r"mean 'gyro_spread_deg_s'"),
        (f"[[runs]]\n{GOOD_RUN}stillness = {{ window_s = -1 }}\n", r"window_s = -1 in 'stillness' in run 'a' must be a "
                                                                   r"positive number"),
        (f"[[runs]]\n{GOOD_RUN}chapters = ['02_allan_varience']\n", r"lists chapter '02_allan_varience'; did you mean "
                                                                    r"'02_allan_variance'\?"),
        (f"[[runs]]\n{GOOD_RUN}chapters = ['03_sine_sweep']\n", r"lists chapter '03_sine_sweep'; .*"),
    ],
)
def test_manifest_errors(tmp_path, text, pattern):
    path = tmp_path / "runs.toml"
    path.write_text(text)
    _raises(load_manifest, path, pattern)


def test_still_and_its_thresholds_in_the_manifest_and_the_layout(tmp_path):
    path = tmp_path / "runs.toml"
    path.write_text(f"[[runs]]\n{GOOD_RUN}still = [[68, 70], [7.0, 60]]\nstillness = {{ gyro_rate_deg_s = 2 }}\n")
    (run,) = load_manifest(path)
    assert run.still == ((7.0, 60.0), (68.0, 70.0)) and run.stillness == {"gyro_rate_deg_s": 2.0}
    path.write_text(f"[[runs]]\n{GOOD_RUN}")
    assert load_manifest(path)[0].still == "all"
    layout = tmp_path / "l.toml"
    layout.write_text('[layout]\nsample_rate_hz = 10\n[devices.d.gyro]\ncolumns = [1]\nunit = '
                      '"deg/s"\n[stillness]\naccel_spread_m_s2 = 0.2\n')
    assert load_layout(layout).stillness == {"accel_spread_m_s2": 0.2}
    layout.write_text('[layout]\nsample_rate_hz = 10\n[devices.d.gyro]\ncolumns = [1]\nunit = '
                      '"deg/s"\n[stillness]\ngravity = 9.8\n')
    _raises(load_layout, layout, r"unknown key 'gravity' in \[stillness\]; did you mean 'gravity_m_s2'")


def test_missing_manifest(tmp_path):
    _raises(load_manifest, tmp_path / "none.toml", "manifest file not found")


def test_manifest_paths_are_relative_to_the_manifest(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "runs.toml"
    path.write_text(f"[[runs]]\n{GOOD_RUN}datasheets = {{ d = 'ds/d.toml' }}\n")
    (run,) = load_manifest(path)
    assert run.csv == tmp_path / "sub" / "a.csv"
    assert run.datasheets["d"] == tmp_path / "sub" / "ds" / "d.toml"
    assert run.chapters == ("01_static_bias", "02_allan_variance", "05_gyro_model")
    path.write_text(f"[[runs]]\n{GOOD_RUN}chapters = ['05_gyro_model', '01_static_bias']\n")
    assert load_manifest(path)[0].chapters == ("01_static_bias", "05_gyro_model")  # always in thesis order


def test_shipped_layouts_and_manifest_load():
    runs = load_manifest(ROOT / "data/runs.toml")
    assert {r.kind for r in runs} == {"static", "sine", "random"}
    for run in runs:
        layout = load_layout(run.layout)
        assert set(run.devices) <= set(layout.devices)
    testbed = load_layout(ROOT / "data/layouts/testbed36.toml")
    assert testbed.devices["epson"]["gyro"].columns == (3, 4, 5)
    assert testbed.devices["sbg"]["gyro"].columns == (33, 34, 35) and testbed.devices["sbg"]["gyro"].unit == "rad/s"
    assert testbed.time_column == 1 and testbed.time_unit == "ms" and testbed.reconstructed
