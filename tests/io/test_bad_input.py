"""A corpus of bad inputs through `make report`: each stops its run with one actionable line, make exits non-zero,
no traceback wall, the good run is still built, and no input file is modified.

Decisions (also in docs/errors.md): errors stop the run; warnings repair or flag and the run goes on.
"""

from __future__ import annotations

import hashlib
import re
import subprocess
import textwrap

import numpy as np
import pandas as pd
import pytest

from imuchar_helpers.analysis.quality import despike, detect_spikes, saturation_warnings, spike_table, unit_warnings

from conftest import ROOT, SIMPLE_LAYOUT, write_simple_csv


def _lines(path):
    return path.read_text().splitlines()


def _mutate(path, fn):
    path.write_text("\n".join(fn(_lines(path))) + "\n")


def _cell(line: str, column: int, value: str) -> str:
    cells = line.split(",")
    cells[column - 1] = value
    return ",".join(cells)


# id -> (how to make the file from a good one, layout text override or None, expected pattern in the FAILED line)
CASES = {
    "missing-file": (lambda p: p.unlink(), None, r"missing-file\.csv: file not found; check the run's csv path"),
    "empty-file": (lambda p: p.write_text(""), None, r"the file is empty"),
    "header-only": (lambda p: _mutate(p, lambda lines: lines[:1]), None, r"has a header but no data rows"),
    "wrong-delimiter": (lambda p: _mutate(p, lambda lines: [x.replace(",", "\t") for x in lines]), None,
                        r"only one column was found: check the layout's delimiter"),
    "missing-column": (lambda p: _mutate(p, lambda lines: [",".join(x.split(",")[:-1]) for x in lines]), None,
                       r"column 'az' \(imu accel z\) is not in the header"),
    "non-numeric": (lambda p: _mutate(p, lambda lines: lines[:50] + [_cell(lines[50], 2, "1.2.3")] + lines[51:]), None,
                    r"line 51, column 2 \(imu gyro x\): '1\.2\.3' is not a number"),
    "nan-run": (lambda p: _mutate(p, lambda lines: lines[:60] + [_cell(x, 3, "nan") for x in lines[60:70]]
                                                   + lines[70:]), None,
                r"line 61, column 3 \(imu gyro y\): 10 NaN value\(s\) starting here"),
    "inf": (lambda p: _mutate(p, lambda lines: lines[:30] + [_cell(lines[30], 7, "inf")] + lines[31:]), None,
            r"line 31, column 7 \(imu accel z\): 1 infinite value"),
    "backwards-time": (lambda p: _mutate(p, lambda lines: lines[:100] + [_cell(lines[100], 1, "10.0")]
                                                          + lines[101:]), None,
                       r"line 101, column 1 \(time\): time goes backwards"),
    "constant-channel": (lambda p: _mutate(p, lambda lines: lines[:1] + [_cell(x, 4, "0.25") for x in lines[1:]]), None,
                         r"imu gyro z is constant \(14\.3239 deg/s\) over all 2000 samples; check the layout's column "
                         r"map"),
    "too-short": (lambda p: _mutate(p, lambda lines: lines[:6]), None,
                  r"lasts 0\.2 s \(5 samples\) but 01_static_bias needs at least 1 s and 10 samples"),
    "misspelt-layout-key": (lambda p: None, SIMPLE_LAYOUT.replace('unit = "ms"', 'unti = "ms"'),
                            r"unknown key 'unti' in \[time\]; did you mean 'unit'\?"),
    "bad-unit": (lambda p: None, SIMPLE_LAYOUT.replace('unit = "rad/s"', 'unit = "rpm"'),
                 r"unit 'rpm' in \[devices\.imu\.gyro\] is not a gyro unit"),
    "not-gzip": (lambda p: p.rename(p.with_suffix(".csv.gz"))
                           or p.with_suffix(".csv.gz").write_bytes(b"not really gzip"), None,
                 r"is named \.gz but is not gzip data"),
    "not-utf8": (lambda p: p.write_bytes(b"\xff\xfe\x00\x01binary\x00junk\n" * 20), None,
                 r"is UTF-16 text; save it as UTF-8"),
    "short-row-inside": (lambda p: _mutate(p, lambda lines: lines[:40] + ["1,2"] + lines[40:]), None,
                         r"line 41: 2 columns where the file has 7; repair or delete the line"),
}


@pytest.mark.slow
@pytest.mark.notebook
def test_bad_input_corpus_through_make(tmp_path):
    entries = []
    fingerprints = {}
    for name, (make_bad, layout_text, _) in CASES.items():
        csv = tmp_path / f"{name}.csv"
        write_simple_csv(csv, n=2000)
        make_bad(csv)
        if name == "not-gzip":
            csv = csv.with_suffix(".csv.gz")
        layout = tmp_path / f"{name}.toml"
        layout.write_text(textwrap.dedent(layout_text or SIMPLE_LAYOUT))
        entries.append(f'[[runs]]\nid = "{name}"\ncsv = "{csv.name}"\nlayout = "{layout.name}"\nkind = '
                       '"static"\nchapters = ["01_static_bias"]\n')
        if csv.exists():
            fingerprints[csv] = hashlib.sha256(csv.read_bytes()).hexdigest()
    good = tmp_path / "good.csv"
    write_simple_csv(good, n=400)
    (tmp_path / "good.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    entries.append('[[runs]]\nid = "good"\ncsv = "good.csv"\nlayout = "good.toml"\nkind = "static"\nchapters = '
                   '["01_static_bias"]\n')
    manifest = tmp_path / "runs.toml"
    manifest.write_text("\n".join(entries))

    out = tmp_path / "reports"
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "-j2", "report", f"RUNS={manifest}",
                             f"OUT={out}"],
                            capture_output=True, text=True)
    assert result.returncode != 0, result.stdout + result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    failed = {line.split()[1].split("/")[0]: line for line in result.stderr.splitlines() if line.startswith("FAILED ")}
    assert set(failed) == set(CASES), f"missing: {set(CASES) - set(failed)}; stderr: {result.stderr[-3000:]}"
    for name, (_, _, pattern) in CASES.items():
        assert re.search(pattern, failed[name]), failed[name]
        status = (out / name / "status" / "01_static_bias.json").read_text()
        assert '"failed"' in status
    assert (out / "good" / "01_static_bias.html").is_file()
    assert f"report: 1 run(s) built, {len(CASES)} failed" in result.stdout
    for path, digest in fingerprints.items():
        assert hashlib.sha256(path.read_bytes()).hexdigest() == digest, f"{path} was modified"


@pytest.mark.slow
@pytest.mark.parametrize(
    "manifest, pattern",
    [
        ('[[runs]]\nid = "a"\ncsv = "a.csv"\nlayout = "l.toml"\nkind = "static"\n' * 2, r"run id 'a' is used by runs 1 "
                                                                                        r"and 2"),
        ('[[runs]]\nid = "a"\ncsv = "a.csv"\nlayuot = "l.toml"\nkind = "static"\n', r"unknown key 'layuot' .*did you "
                                                                                    r"mean 'layout'\?"),
    ],
    ids=["duplicate-id", "misspelt-manifest-key"],
)
@pytest.mark.slow
def test_manifest_errors_stop_make_with_one_line(tmp_path, manifest, pattern):
    path = tmp_path / "runs.toml"
    path.write_text(manifest)
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "report", f"RUNS={path}",
                             f"OUT={tmp_path / 'out'}"],
                            capture_output=True, text=True)
    assert result.returncode != 0
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and re.search(pattern, errors[0]), result.stderr
    assert "Traceback" not in result.stderr


def _channels(**columns):
    frame = pd.DataFrame(columns)
    frame.columns = pd.MultiIndex.from_tuples([tuple(k.split("_")) for k in columns], names=["device", "sensor",
                                                                                             "axis"])
    return frame


def test_unit_that_looks_wrong_is_a_warning_with_evidence():
    rng = np.random.default_rng(0)
    n = 20000
    in_g = _channels(d_accel_x=0.001 * rng.standard_normal(n), d_accel_y=0.001 * rng.standard_normal(n),
                     d_accel_z=1.0 + 0.001 * rng.standard_normal(n))
    (message,) = unit_warnings(in_g, 20.0, source="f.csv", static=True, declared={("d", "accel"): "m/s^2"})
    assert "|g| = 1 m/s^2 at rest with unit 'm/s^2'" in message and 'set unit = "g"' in message
    # A MEMS gyro's noise (0.01 deg/s at 20 Hz, ARW 0.13 deg/√h) written in rad/s but declared deg/s reads 57× too
    # quiet.
    rad_as_deg = _channels(d_gyro_x=np.radians(0.01) * rng.standard_normal(n),
                           d_gyro_y=np.radians(0.01) * rng.standard_normal(n),
                           d_gyro_z=np.radians(0.01) * rng.standard_normal(n))
    (message,) = unit_warnings(rad_as_deg, 20.0, source="f.csv", static=True, declared={("d", "gyro"): "deg/s"})
    assert "if the file is in rad/s" in message
    honest = _channels(d_gyro_x=0.01 * rng.standard_normal(n), d_gyro_y=0.01 * rng.standard_normal(n),
                       d_gyro_z=0.01 * rng.standard_normal(n))
    assert unit_warnings(honest, 20.0, source="f.csv", static=True, declared={}) == []
    assert unit_warnings(in_g, 20.0, source="f.csv", static=False, declared={}) == []  # vibration runs are not judged


def test_saturated_channel_is_flagged():
    x = np.sin(np.linspace(0, 60, 5000)) * 3
    clipped = np.clip(x, -2.0, 2.0)
    (message,) = [m for m in saturation_warnings(_channels(d_gyro_x=clipped), source="f.csv") if "maximum" in m]
    assert "sits at its maximum 2" in message
    assert saturation_warnings(_channels(d_gyro_x=x), source="f.csv") == []


def test_spikes_are_found_and_replaced_but_steps_are_not_spikes():
    rng = np.random.default_rng(5)
    x = 0.01 * rng.standard_normal(10_000)
    x[5000:] += 1.0  # a real step of level
    x[[1234, 7777]] += [0.5, -0.8]  # two single-sample spikes
    report = detect_spikes(x, channel="g x")
    assert report.indices.tolist() == [1234, 7777]
    cleaned = despike(x, report.indices)
    assert abs(cleaned[1234]) < 0.05 and abs(cleaned[7777] - 1.0) < 0.05
    assert detect_spikes(0.01 * rng.standard_normal(100_000)).count == 0
    table = spike_table(_channels(d_gyro_x=x))
    assert table.loc[("d", "gyro", "x"), "spikes"] == 2


