"""The corpus of faulty inputs as one table: each fault kind, what it does to a good run, and the expected outcome.

Every case goes through the same path a chapter takes (manifest, layout, CSV reader), without
a kernel, so the whole table runs in seconds. An error is one line matching the pattern and
naming the file; a warning is an ImucharWarning matching it and the run is read; "works" reads
with no warning. No input file is ever modified.
"""

from __future__ import annotations

import gzip
import hashlib
import os
import re
import textwrap
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from imuchar_helpers.errors import ImucharError, ImucharWarning
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.reading import read_run

from conftest import SIMPLE_LAYOUT, write_simple_csv

RUN = 'id = "r"\ncsv = "run.csv"\nlayout = "l.toml"\nkind = "static"\n'


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _put(path: Path, lines: list[str]) -> None:
    path.write_text("\n".join(lines) + "\n")


def _cell(path: Path, row: int, column: int, value: str) -> None:
    lines = _lines(path)
    cells = lines[row].split(",")
    cells[column - 1] = value
    lines[row] = ",".join(cells)
    _put(path, lines)


def _gz(path: Path, transform=lambda b: b) -> str:
    (path.parent / "run.csv.gz").write_bytes(transform(gzip.compress(path.read_bytes())))
    return "run.csv.gz"


def _wrap(path: Path) -> None:
    lines = _lines(path)
    _put(path, lines[:1] + [f"{(4294967000 + 50 * i) % 2**32}," + ",".join(line.split(",")[1:]) for i,
                            line in enumerate(lines[1:])])


def _replace_csv(path: Path, make) -> str:
    path.unlink()
    make(path)
    return "run.csv"


@dataclass(frozen=True)
class Fault:
    """One fault kind. ``csv`` mutates the good CSV (and may return another csv name); ``layout`` and ``manifest``
    rewrite the good layout's and the run entry's text.
    """

    name: str
    outcome: str  # "error", "warning" or "works"
    pattern: str
    csv: Callable | None = None
    layout: Callable[[str], str] | None = None
    manifest: Callable[[str], str] | None = None


def _layout(old: str, new: str):
    return lambda text: text.replace(old, new)


def _meta(line: str):
    return _layout("header = true", f"header = true\n{line}")


def _entry(extra: str, *, kind: str = "static"):
    return lambda text: text.replace('kind = "static"', f'kind = "{kind}"') + extra + "\n"


FAULTS = [
    # --- the file itself
    Fault("missing-file", "error", r"run\.csv: file not found; check the run's csv path", csv=lambda p: p.unlink()),
    Fault("empty-file", "error", r"the file is empty", csv=lambda p: p.write_text("")),
    Fault("header-only", "error", r"has a header but no data rows", csv=lambda p: _put(p, _lines(p)[:1])),
    Fault("a-folder", "error", r"is a folder, not a CSV file; point the manifest at the CSV file inside it",
          csv=lambda p: _replace_csv(p, Path.mkdir)),
    Fault("a-fifo", "error", r"is a FIFO \(named pipe\), not a CSV file", csv=lambda p: _replace_csv(p, os.mkfifo)),
    Fault("dev-zero", "error", r"/dev/zero: is a character device, not a CSV file",
          manifest=_layout('csv = "run.csv"', 'csv = "/dev/zero"')),
    Fault("symlink-loop", "error", r"a symbolic link loop",
          csv=lambda p: _replace_csv(p, lambda q: os.symlink(q.name, q))),
    Fault("dangling-symlink", "error", r"a symbolic link to gone\.csv, which does not exist",
          csv=lambda p: _replace_csv(p, lambda q: os.symlink("gone.csv", q))),
    Fault("unreadable", "error", r"permission denied", csv=lambda p: p.chmod(0)),
    Fault("gzip-named-csv", "error", r"is gzip-compressed data named \.csv; rename it to run\.csv\.gz",
          csv=lambda p: p.write_bytes(gzip.compress(p.read_bytes()))),
    Fault("not-gzip", "error", r"is named \.gz but is not gzip data",
          csv=lambda p: (p.parent / "run.csv.gz").write_bytes(b"plain") and "run.csv.gz"),
    Fault("truncated-gzip", "error", r"the gzip data is truncated .*copy the file again",
          csv=lambda p: _gz(p, lambda b: b[: len(b) // 2])),
    Fault("trailing-garbage-gzip", "error", r"has bytes after the end of its gzip data \(trailing garbage\)",
          csv=lambda p: _gz(p, lambda b: b + b"garbage!")),
    Fault("corrupt-gzip", "error", r"the gzip data is (corrupt|truncated)",
          csv=lambda p: _gz(p, lambda b: b[:40] + bytes(x ^ 0x55 for x in b[40:80]) + b[80:])),
    Fault("gzip-works", "works", "", csv=_gz),
    Fault("zip-archive", "error", r"is a ZIP archive", csv=lambda p: p.write_bytes(b"PK\x03\x04" + bytes(64))),
    Fault("utf16-bom", "error", r"is UTF-16 text; save it as UTF-8",
          csv=lambda p: p.write_bytes(p.read_text().encode("utf-16"))),
    Fault("utf16-no-bom", "error", r"looks like UTF-16 text without a byte-order mark",
          csv=lambda p: p.write_bytes(p.read_text().encode("utf-16-le"))),
    Fault("lvm-file", "error", r"LabVIEW measurement \(\.lvm\) file.*format = \"lvm\"",
          csv=lambda p: p.write_text("LabVIEW Measurement\t\nWriter_Version\t2\n")),
    Fault("rosbag-file", "error", r"is a ROS 1 bag, not CSV text; set format = \"rosbag\"",
          csv=lambda p: p.write_bytes(b"#ROSBAG V2.0\n" + bytes(64))),
    Fault("ulog-file", "error", r"is a PX4 ULog, not CSV text; set format = \"ulog\"",
          csv=lambda p: p.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(64))),
    Fault("latin1-cell", "error", r"line 31: byte 0xE9 is not UTF-8 .*save it as UTF-8",
          csv=lambda p: p.write_bytes(b"\n".join(line.replace(b"0.", b"0\xe9", 1) if i == 30 else line for i,
                                                 line in enumerate(p.read_bytes().split(b"\n"))))),
    Fault("latin1-header", "error", r"line 1: byte 0xB5 is not UTF-8",
          csv=lambda p: p.write_bytes(p.read_bytes().replace(b"t_ms", b"t_\xb5s", 1))),
    Fault("nul-tail", "error", r"line 202: the file ends in 200000 NUL bytes .*head -n 201",
          csv=lambda p: p.write_bytes(p.read_bytes() + bytes(200_000))),
    Fault("nul-inside", "error", r"line 16: holds NUL bytes",
          csv=lambda p: p.write_bytes(p.read_bytes()[:2000] + bytes(3) + p.read_bytes()[2000:])),
    Fault("bom-and-crlf", "works", "",
          csv=lambda p: p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes().replace(b"\n", b"\r\n"))),
    # --- rows and cells
    Fault("truncated-last-line", "warning", r"line 202: truncated last line dropped",
          csv=lambda p: p.write_text(p.read_text() + "123,4")),
    Fault("short-row-inside", "error", r"line 41: 2 columns where the file has 7",
          csv=lambda p: _put(p, _lines(p)[:40] + ["1,2"] + _lines(p)[40:])),
    Fault("wide-row-inside", "error", r"line 31: 9 columns where the file has 7",
          csv=lambda p: _put(p, _lines(p)[:30] + [_lines(p)[30] + ",1,2"] + _lines(p)[31:])),
    Fault("wrong-delimiter", "error", r"only one column was found: check the layout's delimiter",
          csv=lambda p: _put(p, [line.replace(",", ";") for line in _lines(p)])),
    Fault("missing-column", "error", r"column 'az' \(imu accel z\) is not in the header",
          csv=lambda p: _put(p, [",".join(line.split(",")[:-1]) for line in _lines(p)])),
    Fault("misspelt-column", "error", r"column 'gz' .* not in the header; did you mean 'g_z'\?",
          csv=lambda p: _put(p, [_lines(p)[0].replace("gz", "g_z")] + _lines(p)[1:])),
    Fault("non-numeric", "error", r"line 51, column 2 \(imu gyro x\): '1\.2\.3' is not a number",
          csv=lambda p: _cell(p, 50, 2, "1.2.3")),
    Fault("empty-cell", "error", r"line 21, column 3 \(imu gyro y\): 1 empty cell\(s\) starting here",
          csv=lambda p: _cell(p, 20, 3, "")),
    Fault("nan-cells", "error", r"line 61, column 3 \(imu gyro y\): 1 NaN value\(s\)",
          csv=lambda p: _cell(p, 60, 3, "nan")),
    Fault("inf-cell", "error", r"line 31, column 7 \(imu accel z\): 1 infinite value\(s\)",
          csv=lambda p: _cell(p, 30, 7, "inf")),
    Fault("line-after-blank-line", "error", r"line 22, column 2 \(imu gyro x\): 1 NaN",
          csv=lambda p: (_cell(p, 20, 2, "nan"), _put(p, _lines(p)[:10] + [""] + _lines(p)[10:]))),
    Fault("overflow-after-scaling", "error", r"line 21, column 2 \(imu gyro x\): 1e\+308 overflows to infinity when "
                                             r"converted from 'rad/s'",
          csv=lambda p: _cell(p, 20, 2, "1e308")),
    Fault("beyond-any-gyro", "error", r"5000 rad/s is 2\.86e\+05 deg/s, beyond any gyro",
          csv=lambda p: _cell(p, 20, 2, "5000")),
    Fault("beyond-any-accelerometer", "error", r"beyond any accel", csv=lambda p: _cell(p, 20, 7, "2e5")),
    Fault("header-with-header-false", "error", r"line 1: the first row is all names \(t_ms, gx, gy, gz \.\.\.\), a "
                                               r"header, but the layout l\.toml says header = false",
          layout=lambda t: t.replace("header = true", "header = false").replace('"t_ms"', "1")
                            .replace('["gx", "gy", "gz"]', "[2, 3, 4]").replace('["ax", "ay", "az"]', "[5, 6, 7]")),
    Fault("numeric-header", "error", r"line 1: the header row is all numbers .*set header = false",
          csv=lambda p: _put(p, _lines(p)[1:])),
    # --- time
    Fault("backwards-time", "error", r"line 101, column 1 \(time\): time goes backwards .*sort the rows",
          csv=lambda p: _cell(p, 100, 1, "10.0")),
    Fault("counter-wrap", "error", r"the time counter wraps around .*32-bit counter.*unwrap it", csv=_wrap),
    Fault("repeated-timestamp", "warning", r"line 7: 1 repeated timestamp",
          csv=lambda p: _cell(p, 6, 1, _lines(p)[5].split(",")[0])),
    Fault("ms-declared-s", "error", r"with time column unit 's' the median time step is 50 s, a 0\.02 Hz record.*set "
                                    r"unit = \"ms\"",
          layout=_layout('unit = "ms"', 'unit = "s"')),
    Fault("ms-declared-ns", "error", r"with time column unit 'ns' .*set unit = \"ms\"", layout=_layout('unit = "ms"',
                                                                                                       'unit = "ns"')),
    Fault("too-few-samples", "error", r"only 1 sample\(s\)", csv=lambda p: _put(p, _lines(p)[:2])),
    # --- the layout
    Fault("tab-written-as-backslash-t", "error", r"delimiter = '\\t' in \[layout\] is not a tab but 2 characters; "
                                                 r"write delimiter = \"\\t\"",
          layout=_meta("delimiter = '\\t'")),
    Fault("two-character-delimiter", "error", r"delimiter in \[layout\] must be one character",
          layout=_meta('delimiter = ", "')),
    Fault("dot-delimiter", "error", r"delimiter '\.' in \[layout\] cannot separate numbers",
          layout=_meta('delimiter = "."')),
    Fault("rate-nan", "error", r"'sample_rate_hz' in \[layout\] must be a positive finite number of Hz, not nan",
          layout=_meta("sample_rate_hz = nan")),
    Fault("rate-inf", "error", r"must be a positive finite number of Hz, not inf",
          layout=_meta("sample_rate_hz = inf")),
    Fault("rate-negative", "error", r"must be a positive finite number of Hz", layout=_meta("sample_rate_hz = -5.0")),
    Fault("rate-10x-off", "error", r"sample_rate_hz = 200 in \[layout\] but the time column of run\.csv gives 20 Hz "
                                   r"\(10× apart\)", layout=_meta("sample_rate_hz = 200.0")),
    Fault("rate-3-percent-off", "warning", r"sample_rate_hz = 20\.6 in \[layout\] is 3\.0 % from the time column's 20 "
                                           r"Hz; the override is the run.s rate",
          layout=_meta("sample_rate_hz = 20.6")),
    Fault("rate-agrees", "works", "", layout=_meta("sample_rate_hz = 20.05")),
    Fault("column-mapped-twice", "error", r"column 'gx' is mapped twice, as imu gyro x and as imu gyro y",
          layout=_layout('["gx", "gy", "gz"]', '["gx", "gx", "gz"]')),
    Fault("time-mapped-as-gyro", "error", r"column 't_ms' is mapped twice, as time and as imu gyro x",
          layout=_layout('["gx", "gy", "gz"]', '["t_ms", "gy", "gz"]')),
    Fault("name-and-index-same-column", "error", r"column 2 \('gx'\) is mapped twice, as imu gyro x and as imu accel x",
          layout=lambda t: t.replace('["gx", "gy", "gz"]', '[2, "gy", "gz"]').replace('["ax", "ay", "az"]',
                                                                                      '["gx", "ay", "az"]')),
    Fault("header-as-string", "error", r"'header' in \[layout\] must be true or false \(without quotes\)",
          layout=_layout("header = true", 'header = "true"')),
    Fault("misspelt-layout-key", "error", r"unknown key 'unti' in \[time\]; did you mean 'unit'\?",
          layout=_layout('unit = "ms"', 'unti = "ms"')),
    Fault("bad-gyro-unit", "error", r"unit 'rpm' in \[devices\.imu\.gyro\] is not a gyro unit",
          layout=_layout('unit = "rad/s"', 'unit = "rpm"')),
    Fault("html-in-device-name", "error", r"device name '<img src=x onerror=alert\(1\)>' is not allowed",
          layout=lambda t: t.replace("[devices.imu.gyro]", '[devices."<img src=x onerror=alert(1)>".gyro]')
          .replace("[devices.imu.accel]", '[devices."<img src=x onerror=alert(1)>".accel]')),
    Fault("layout-is-a-folder", "error", r"is a folder; point it at the layout's \.toml file",
          manifest=_layout('layout = "l.toml"', 'layout = "."')),
    Fault("layout-missing", "error", r"nope\.toml: layout file not found", manifest=_layout('layout = "l.toml"',
                                                                                            'layout = "nope.toml"')),
    Fault("sensor-not-a-table", "error", r"\[devices\.imu\.gyro\] must be a table",
          layout=lambda t: t.split("[devices.imu.gyro]")[0] + "[devices.imu]\ngyro = 3\n"),
    # --- the manifest
    Fault("synthetic-as-string", "error", r"'synthetic' in run 'r' must be true or false \(without quotes\), not "
                                          r"'false'", manifest=_entry('synthetic = "false"')),
    Fault("thesis-as-number", "error", r"'thesis' in run 'r' must be true or false", manifest=_entry("thesis = 1")),
    Fault("levels-grms-strings", "error", r"'levels_grms' in run 'r' must be a list such as \[0\.125, 0\.25, 0\.5\], "
                                          r"not \['a'\]", manifest=_entry('levels_grms = ["a"]', kind="sine")),
    Fault("levels-grms-not-a-list", "error", r"'levels_grms' in run 'r' must be a list .* not 0\.5",
          manifest=_entry("levels_grms = 0.5", kind="sine")),
    Fault("levels-grms-negative", "error", r"'levels_grms' in run 'r' must be positive finite",
          manifest=_entry("levels_grms = [-0.5]", kind="sine")),
    Fault("segments-numbers", "error", r"'segments' in run 'r' must be a list such as",
          manifest=_entry("segments = [1, 2]", kind="sine")),
    Fault("segment-ends-before-start", "error", r"segment 1 of run 'r' starts at 5\.0 s but ends at 2\.0 s",
          manifest=_entry('segments = [{ label = "a", start_s = 5.0, end_s = 2.0 }]', kind="sine")),
    Fault("devices-empty", "error", r"'devices' in run 'r' is empty; list at least one device",
          manifest=_entry("devices = []")),
    Fault("devices-unknown", "error", r"device 'imu2' is not in the layout l\.toml; its devices are imu",
          manifest=_entry('devices = ["imu2"]')),
    Fault("vibration-axis-w", "error", r"'vibration_axis' in run 'r' is 'w'; use one of x, y, z",
          manifest=_entry('vibration_axis = "w"', kind="sine")),
    Fault("title-as-number", "error", r"'title' in run 'r' must be a string in quotes", manifest=_entry("title = 5")),
    Fault("html-title-works", "works", "", manifest=_entry('title = "<script>alert(0)</script>"')),
    Fault("misspelt-manifest-key", "error", r"unknown key 'layuot' .*did you mean 'layout'\?",
          manifest=_layout("layout =", "layuot =")),
    Fault("unknown-kind", "error", r"kind 'vibe'; use one of static, sine, random", manifest=_layout('kind = "static"',
                                                                                                     'kind = "vibe"')),
    Fault("id-backtick", "error", r"run id 'a`touch x`' is not allowed; use ASCII letters, digits",
          manifest=_layout('id = "r"', 'id = "a`touch x`"')),
    Fault("id-dollar-paren", "error", r"run id 'a\$\(touch x\)' is not allowed",
          manifest=_layout('id = "r"', 'id = "a$(touch x)"')),
    Fault("id-semicolon", "error", r"run id 'a;b' is not allowed", manifest=_layout('id = "r"', 'id = "a;b"')),
    Fault("id-glob", "error", r"run id 'imu\*' is not allowed", manifest=_layout('id = "r"', 'id = "imu*"')),
    Fault("id-index-html", "error", r"run id 'index\.html' is a name the report folder uses itself",
          manifest=_layout('id = "r"', 'id = "index.html"')),
    Fault("id-index", "error", r"run id 'Index' is a name the report folder uses itself",
          manifest=_layout('id = "r"', 'id = "Index"')),
    Fault("id-too-long", "error", r"run id 'aaaa.*' is not allowed; .*at most 100 characters",
          manifest=_layout('id = "r"', f'id = "{"a" * 101}"')),
    Fault("id-nul", "error", r"run id 'a\\x00b' is not allowed", manifest=_layout('id = "r"', 'id = "a\\u0000b"')),
    Fault("id-dot-dot", "error", r"run id '\.\.' is not allowed", manifest=_layout('id = "r"', 'id = ".."')),
    Fault("id-empty", "error", r"run id '' is not allowed", manifest=_layout('id = "r"', 'id = ""')),
    Fault("ids-differ-in-case", "error", r"run id 'R' is used by runs 1 and 2 \(as 'r'",
          manifest=lambda t: t + "\n[[runs]]\n" + RUN.replace('id = "r"', 'id = "R"')),
    Fault("good-run", "works", ""),
]


def test_the_corpus_has_at_least_forty_fault_kinds():
    assert len({f.name for f in FAULTS}) == len(FAULTS) >= 40


@pytest.mark.parametrize("fault", FAULTS, ids=[f.name for f in FAULTS])
def test_fault(tmp_path, fault):
    if fault.name == "unreadable" and os.geteuid() == 0:
        pytest.skip("root reads a file whatever its permissions")
    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=200)
    csv_name = (fault.csv(csv) if fault.csv else None) or "run.csv"
    csv_name = csv_name if isinstance(csv_name, str) else "run.csv"
    (tmp_path / "l.toml").write_text((fault.layout or (lambda t: t))(textwrap.dedent(SIMPLE_LAYOUT)))
    entry = RUN.replace('csv = "run.csv"', f'csv = "{csv_name}"')
    manifest = tmp_path / "runs.toml"
    manifest.write_text("[[runs]]\n" + (fault.manifest or (lambda t: t))(entry))
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in tmp_path.iterdir()
              if p.is_file() and not p.is_symlink() and os.access(p, os.R_OK)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImucharWarning)
        try:
            (run,) = load_manifest(manifest)[:1]
            data = read_run(run.csv, load_layout(run.layout), devices=run.devices)
        except ImucharError as exc:
            message = str(exc)
            assert fault.outcome == "error", f"{fault.name} raised {message}"
            assert "\n" not in message
            assert re.search(fault.pattern, message), message
            assert str(tmp_path) in message or "/dev/zero" in message, "the message names the file"
        else:
            assert fault.outcome != "error", f"{fault.name} should fail with /{fault.pattern}/"
            messages = [str(w.message) for w in caught if issubclass(w.category, ImucharWarning)]
            if fault.outcome == "warning":
                assert any(re.search(fault.pattern, m) for m in messages), messages
            else:
                assert messages == [], messages
            assert len(data) >= 199 and data.sha256 == hashlib.sha256((tmp_path / csv_name).read_bytes()).hexdigest()
    after = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in before}
    assert after == before, "input files are never modified"
