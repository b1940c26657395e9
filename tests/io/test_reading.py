"""Reading runs through layouts: known answers, repairs, and one-line errors that say where and what to fix."""

from __future__ import annotations

import gzip
import hashlib
import math
import re

import numpy as np
import pytest

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

from conftest import write_simple_csv


def test_units_are_converted_to_deg_s_and_m_s2(simple_run):
    csv, layout_path, cols = simple_run
    run = read_run(csv, load_layout(layout_path))
    np.testing.assert_allclose(run.values("imu", "gyro")[:, 0], np.degrees(cols["gx"]), rtol=1e-15)
    np.testing.assert_allclose(run.values("imu", "accel")[:, 2], cols["az"] * STANDARD_GRAVITY_M_S2, rtol=1e-15)
    np.testing.assert_allclose(run.time_s, cols["t_ms"] / 1000.0)
    assert run.sample_rate_hz == pytest.approx(20.0)
    assert run.rate_source == "mean time step"
    assert run.devices == ("imu",)
    assert run.sensors("imu") == ("gyro", "accel")


def test_index_columns_and_rate_override(tmp_path):
    csv = tmp_path / "noheader.csv"
    csv.write_text("\n".join(f"{i * 50},{i},{0.1 * i},{0.2},{0.3}" for i in range(10)) + "\n")
    layout = tmp_path / "idx.toml"
    layout.write_text('[layout]\nheader = false\nsample_rate_hz = 20.1\n[time]\ncolumn = 1\nunit = "ms"\n'
                      '[devices.d.gyro]\ncolumns = [3, 4, 5]\nunit = "deg/s"\n')
    run = read_run(csv, load_layout(layout))
    assert run.values("d", "gyro")[3, 0] == pytest.approx(0.3)
    assert run.sample_rate_hz == 20.1 and run.rate_source == "layout override"


def test_gzip_bom_and_windows_line_endings_simply_work(tmp_path, simple_layout):
    plain = tmp_path / "plain.csv"
    cols = write_simple_csv(plain, n=50)
    text = plain.read_text()
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    gz = tmp_path / "run.csv.gz"
    gz.write_bytes(gzip.compress(text.encode()))
    layout = load_layout(simple_layout)
    for path in (bom, gz):
        run = read_run(path, layout)
        assert len(run) == 50
        np.testing.assert_allclose(run.values("imu", "gyro")[:, 1], np.degrees(cols["gy"]))


def test_truncated_last_line_is_dropped_with_a_warning(tmp_path, simple_layout):
    csv = tmp_path / "cut.csv"
    write_simple_csv(csv, n=30)
    csv.write_text(csv.read_text() + "2000.0,0.001,0.0")  # the logger stopped mid-row
    with pytest.warns(ImucharWarning, match=r"line 32: truncated last line dropped"):
        run = read_run(csv, load_layout(simple_layout))
    assert len(run) == 30
    assert run.warnings and "truncated" in run.warnings[0]


def test_repeated_timestamps_are_kept_with_a_warning(tmp_path, simple_layout):
    csv = tmp_path / "rep.csv"
    write_simple_csv(csv, n=20)
    lines = csv.read_text().splitlines()
    lines[5] = lines[4].split(",")[0] + "," + ",".join(lines[5].split(",")[1:])
    csv.write_text("\n".join(lines) + "\n")
    with pytest.warns(ImucharWarning, match="repeated timestamp"):
        run = read_run(csv, load_layout(simple_layout))
    assert len(run) == 20


def _error(csv, layout_path) -> str:
    with pytest.raises(ImucharError) as info:
        read_run(csv, load_layout(layout_path))
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    "mutate, pattern",
    [
        (lambda lines: lines[:1], r"header but no data rows"),
        (lambda lines: [], r"empty"),
        (lambda lines: lines[:7] + [lines[7].replace(lines[7].split(",")[2], "1.2.3", 1)] + lines[8:],
         r"line 8, column 3 \(imu gyro y\): '1\.2\.3' is not a number"),
        (lambda lines: lines[:4] + [lines[4].replace(lines[4].split(",")[1], "nan", 1)] + lines[5:],
         r"line 5, column 2 \(imu gyro x\): 1 NaN value"),
        (lambda lines: [lines[0].replace("gz", "g_z")] + lines[1:], r"column 'gz' .* not in the header; did you mean "
                                                                    r"'g_z'\?"),
        (lambda lines: [line.replace(",", ";") for line in lines],
         r"only one column was found: check the layout's delimiter"),
        (lambda lines: lines[:10] + [lines[12], lines[11], lines[10]] + lines[13:], r"line 12, column 1 \(time\): time "
                                                                                    r"goes backwards"),
    ],
    ids=["header-only", "empty", "non-numeric", "nan", "missing-column", "wrong-delimiter", "backwards-time"],
)
def test_bad_files_get_one_line_that_names_the_place(tmp_path, simple_layout, mutate, pattern):
    csv = tmp_path / "bad.csv"
    write_simple_csv(csv, n=40)
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(mutate(lines)) + ("\n" if mutate(lines) else ""))
    before = hashlib.sha256(csv.read_bytes()).hexdigest()
    message = _error(csv, simple_layout)
    assert re.search(pattern, message), message
    assert str(csv) in message or "the file" in message
    assert hashlib.sha256(csv.read_bytes()).hexdigest() == before, "input files are never modified"


def test_missing_file(tmp_path, simple_layout):
    assert "file not found" in _error(tmp_path / "nope.csv", simple_layout)


def test_index_beyond_the_last_column(tmp_path):
    csv = tmp_path / "narrow.csv"
    csv.write_text("1,2,3\n4,5,6\n")
    layout = tmp_path / "wide.toml"
    layout.write_text('[layout]\nheader = false\nsample_rate_hz = 1.0\n[devices.d.gyro]\ncolumns = [1, 2, 36]\nunit = '
                      '"deg/s"\n')
    assert "column 36, but the file has 3 columns" in _error(csv, layout)


def test_real_samsung_recording_reads_with_its_layout():
    from conftest import ROOT

    run = read_run(ROOT / "data/real/samsung_galaxy_s5_static_10Hz.csv.gz",
                   load_layout(ROOT / "data/layouts/samsung_s5.toml"))
    assert len(run) == 214_800
    assert run.sample_rate_hz == pytest.approx(10.0, rel=1e-6)
    # data/README.md: measured gyro means about -0.01334 / -0.00872 / -0.03452 rad/s.
    means = run.values("phone", "gyro").mean(axis=0)
    np.testing.assert_allclose(np.radians(means), [-0.01334, -0.00872, -0.03452], atol=5e-5)
    assert math.isclose(run.values("phone", "accel")[:, 2].mean(), 10.028, abs_tol=1e-3)


def test_one_rate_rule_for_every_reader(tmp_path):
    """The layout's sample_rate_hz is the rate (source "layout override"); else (n − 1)/span, named by the reader."""
    from imuchar_helpers.io.layout import load_layout
    from imuchar_helpers.io.reading import RATE_OVERRIDE, sample_rate

    from conftest import imu_layout

    (tmp_path / "timed.toml").write_text(imu_layout())
    (tmp_path / "stated.toml").write_text(imu_layout(sample_rate_hz=50.0))
    timed, stated = load_layout(tmp_path / "timed.toml"), load_layout(tmp_path / "stated.toml")
    assert sample_rate(timed, 401, 10.0, 30.0, source="f") == (20.0, "mean time step")
    assert sample_rate(timed, 401, 10.0, 30.0, source="f",
                       step_name="mean header-stamp step")[1] == "mean header-stamp step"
    assert sample_rate(stated, 401, 10.0, 30.0, source="f") == (50.0, RATE_OVERRIDE)
    with pytest.raises(ImucharError, match=r"^f: only 1 sample\(s\) with distinct times"):
        sample_rate(timed, 1, 3.0, 3.0, source="f")
    with pytest.raises(ImucharError, match="only 5 sample"):
        sample_rate(timed, 5, 3.0, 3.0, source="f")
