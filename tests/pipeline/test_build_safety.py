"""The build against hostile manifests and paths, failures of any kind, concurrent builds and same-mtime edits.

The fast tests call the build's functions; those marked ``slow`` call ``make report``.
"""

from __future__ import annotations

import errno
import gzip
import json
import os
import re
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.out_folder import check_out
from imuchar_helpers.pipeline import execute
from imuchar_helpers.pipeline.messages import ChapterFailure, describe_failure
from imuchar_helpers.pipeline.plan import plan
from imuchar_helpers.pipeline.records import read_status

from conftest import ROOT, SIMPLE_LAYOUT, write_simple_csv

HOSTILE = "dir with spaces $(shell touch pwned-make) `touch pwned-tick` ; #x"


def _run_entry(run_id: str, csv: str = "run.csv", layout: str = "simple.toml", extra: str = "") -> str:
    return (f'[[runs]]\nid = "{run_id}"\ncsv = "{csv}"\nlayout = "{layout}"\nkind = "static"\n'
            f'chapters = ["01_static_bias"]\n{extra}')


def _project(folder: Path, entries: str, n: int = 400) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    write_simple_csv(folder / "run.csv", n=n)
    (folder / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    manifest = folder / "runs.toml"
    manifest.write_text(entries)
    return manifest


def _env() -> dict:
    """The environment of this process without a calling make's flags (the tests run the same under make test)."""
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}


def _make(manifest: Path, out: Path, *extra: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), *extra, "report", f"RUNS={manifest}",
                           f"OUT={out}"],
                          capture_output=True, text=True, env=_env(), **kw)


def _pwned(*folders: Path) -> list[Path]:
    return [p for folder in folders for p in folder.rglob("pwned*")]


# ---------------------------------------------------------------------------------------------------------------
# Fast: the plan, the failure path, OUT


def test_the_plan_names_no_user_text_and_passes_paths_through_a_file(tmp_path, monkeypatch):
    folder = tmp_path / HOSTILE
    manifest = _project(folder, _run_entry("r.1_a-b"))
    out = folder / "out $(x) `y`"
    monkeypatch.chdir(ROOT)
    text = plan(manifest, out).read_text()
    for fragment in ("spaces", "$(shell", "`", ";", "#x", str(tmp_path)):
        assert fragment not in text.split("\n", 2)[2], fragment
    context = json.loads((out / ".build" / "context.json").read_text())
    assert context["runs"] == str(manifest) and context["out"] == str(out)
    assert (out / ".build" / "inputs" / "r.1_a-b" / "01_static_bias.sha256").is_file()


def test_a_same_mtime_replacement_changes_the_chapters_input_stamp(tmp_path, monkeypatch):
    manifest = _project(tmp_path, _run_entry("r"))
    out = tmp_path / "out"
    monkeypatch.chdir(ROOT)
    plan(manifest, out)
    stamp = out / ".build" / "inputs" / "r" / "01_static_bias.sha256"
    first, first_mtime = stamp.read_text(), stamp.stat().st_mtime_ns
    plan(manifest, out)
    assert stamp.stat().st_mtime_ns == first_mtime, "an unchanged input leaves the stamp alone (nothing to rebuild)"
    csv = tmp_path / "run.csv"
    st = csv.stat()
    write_simple_csv(csv, n=400, seed=7)  # the same size class, other bytes
    os.utime(csv, ns=(st.st_atime_ns, st.st_mtime_ns))
    time.sleep(0.01)
    plan(manifest, out)
    assert stamp.read_text() != first and stamp.stat().st_mtime_ns > first_mtime


def test_any_exception_in_a_chapter_is_one_line_with_a_log_and_the_status_failed(tmp_path, monkeypatch, capsys):
    manifest = _project(tmp_path, _run_entry("r"))
    out = tmp_path / "out"

    def boom(*args, **kwargs):
        raise TypeError("unsupported operand type(s) for *: 'NoneType' and 'float'")

    monkeypatch.setattr(execute, "_execute", boom)
    assert execute.run_chapter(manifest, out, "r", "01_static_bias") is False
    (line,) = capsys.readouterr().err.splitlines()
    assert (line.startswith("FAILED r/01_static_bias: TypeError: unsupported operand")
            and "the full traceback is in" in line)
    log = out / ".build" / "logs" / "r" / "01_static_bias.log"
    assert "Traceback (most recent call last)" in log.read_text() and str(log.name) in line
    assert read_status(out / "r", "01_static_bias")["status"] == "failed"
    assert not (out / ".build" / "done" / "r" / "01_static_bias.ok").exists(), "a failed chapter is rebuilt next time"


def test_an_input_fault_is_caught_before_a_kernel_starts(tmp_path, monkeypatch, capsys):
    manifest = _project(tmp_path, _run_entry("r", csv="nowhere.csv"))
    monkeypatch.setattr(execute, "_execute", lambda *a, **k: pytest.fail("no kernel for a missing file"))
    assert not execute.run_chapter(manifest, tmp_path / "out", "r", "01_static_bias")
    (line,) = capsys.readouterr().err.splitlines()
    assert "nowhere.csv: file not found" in line and "Traceback" not in line and "log" not in line


@pytest.mark.parametrize("error, fix", [
    (OSError(errno.ENOSPC, "No space left on device"), "the disk is full"),
    (OSError(errno.EROFS, "Read-only file system"), "read-only disk: choose a writable OUT="),
    (OSError(errno.ELOOP, "Too many levels of symbolic links"), "symbolic link loop"),
    (ChapterFailure("OSError", "[Errno 28] No space left on device: 'x'", "cell 3 of 01_static_bias"),
     "the disk is full"),
    (ChapterFailure("UnicodeDecodeError", "'utf-8' codec can't decode byte 0xe9", "cell 2"), "save it as UTF-8"),
    (ChapterFailure("DeadKernelError", "Kernel died", "running 01_static_bias"), "kernel died"),
    (ChapterFailure("ZeroDivisionError", "division by zero", "cell 9"), "report it with the log"),
])
def test_failures_that_are_not_the_projects_own_get_a_fix(error, fix):
    message = describe_failure(error, Path("reports/.build/logs/r/01.log"))
    assert fix in message and "\n" not in message and "reports/.build/logs/r/01.log" in message


@pytest.mark.parametrize("out", ["", "  ", "/", "."])
def test_an_empty_or_dangerous_out_is_refused(out, monkeypatch):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ImucharError, match=r"OUT"):
        check_out(out)


# ---------------------------------------------------------------------------------------------------------------
# Slow: through make


@pytest.mark.slow
@pytest.mark.parametrize("run_id", ["a`touch pwned-tick`", "a$(touch pwned-sub)", "a;touch pwned-semi"])
def test_a_hostile_run_id_runs_nothing_and_prints_one_line(tmp_path, run_id):
    manifest = _project(tmp_path, _run_entry(run_id))
    result = _make(manifest, tmp_path / "out", cwd=tmp_path)
    assert result.returncode != 0
    lines = [line for line in result.stderr.splitlines() if not re.match(r"make(\[\d+\])?: \*\*\*", line)]
    assert (len(lines) == 1 and lines[0].startswith("error: ") and repr(run_id) in lines[0]
            and "not allowed" in lines[0]), result.stderr
    assert _pwned(tmp_path, ROOT) == [], "nothing was executed"
    assert "Traceback" not in result.stdout + result.stderr


@pytest.mark.slow
@pytest.mark.notebook
def test_runs_and_out_with_spaces_and_shell_syntax_build(tmp_path):
    folder = tmp_path / HOSTILE
    manifest = _project(folder, _run_entry("r"))
    out = folder / "out dir;$(shell touch pwned-out)"
    result = _make(manifest, out, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (out / "r" / "01_static_bias.html").is_file() and (out / "index.html").is_file()
    assert _pwned(tmp_path, ROOT) == []


@pytest.mark.slow
@pytest.mark.notebook
def test_one_good_run_and_three_broken_ones(tmp_path):
    write_simple_csv(tmp_path / "big.csv", n=4000)
    packed = gzip.compress((tmp_path / "big.csv").read_bytes())
    (tmp_path / "truncated.csv.gz").write_bytes(packed[: len(packed) // 2])
    entries = _run_entry("good") + _run_entry("truncated",
                                              csv="truncated.csv.gz") + _run_entry("latin1", csv="latin1.csv") \
        + _run_entry("tab", layout="tab.toml")
    manifest = _project(tmp_path, entries)
    rows = (tmp_path / "run.csv").read_bytes().split(b"\n")
    rows[30] = rows[30].replace(b"0.", b"0\xe9", 1)
    (tmp_path / "latin1.csv").write_bytes(b"\n".join(rows))
    (tmp_path / "tab.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT).replace("header = true",
                                                                              "header = true\ndelimiter = '\\t'"))
    out = tmp_path / "out"
    result = _make(manifest, out, "-j2")
    assert result.returncode != 0
    assert "Traceback" not in result.stdout + result.stderr
    assert (out / "good" / "01_static_bias.html").is_file()
    failed = {line.split()[1].rstrip(":"): line for line in result.stderr.splitlines() if line.startswith("FAILED ")}
    assert set(failed) == {"truncated/01_static_bias", "latin1/01_static_bias", "tab/01_static_bias"}, result.stderr
    index = (out / "index.html").read_text()
    assert index.count("✘ failed") == 3
    for reason in ("the gzip data is truncated", "byte 0xE9 is not UTF-8", "is not a tab but 2 characters"):
        assert reason in index
    assert "report: 1 run(s) built, 3 failed" in result.stdout


@pytest.mark.slow
@pytest.mark.notebook
def test_two_builds_into_one_out_then_a_third_all_ok(tmp_path):
    manifest = _project(tmp_path, _run_entry("a") + _run_entry("b"))
    out = tmp_path / "out"
    command = ["make", "--no-print-directory", "-C", str(ROOT), "report", f"RUNS={manifest}", f"OUT={out}"]
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    time.sleep(1.0)
    second = subprocess.run(command, capture_output=True, text=True, env=_env())
    first_out, first_err = first.communicate()
    assert first.returncode == 0, first_err
    assert second.returncode == 0, second.stderr
    assert "waiting: another build" in second.stderr
    assert "running" not in second.stderr, "the second build finds the first one's chapters up to date"
    third = subprocess.run(command, capture_output=True, text=True, env=_env())
    assert third.returncode == 0, third.stderr
    for run_id in ("a", "b"):
        assert read_status(out / run_id, "01_static_bias")["status"] == "ok"
    assert "report: 2 run(s) built, 0 failed" in third.stdout


@pytest.mark.slow
@pytest.mark.notebook
def test_a_csv_replaced_with_the_same_mtime_is_reanalysed(tmp_path):
    manifest = _project(tmp_path, _run_entry("r"))
    out = tmp_path / "out"
    assert _make(manifest, out).returncode == 0
    csv = tmp_path / "run.csv"
    old = json.loads((out / "r" / "metrics.json").read_text())["source"]["sha256"]
    st = csv.stat()
    write_simple_csv(csv, n=400, seed=99)
    os.utime(csv, ns=(st.st_atime_ns, st.st_mtime_ns))
    result = _make(manifest, out)
    assert result.returncode == 0 and "running r/01_static_bias" in result.stderr
    import hashlib

    new = json.loads((out / "r" / "metrics.json").read_text())["source"]["sha256"]
    assert new != old and new == hashlib.sha256(csv.read_bytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.notebook
def test_killing_make_stops_the_whole_build(tmp_path):
    manifest = _project(tmp_path, _run_entry("r"), n=20_000)
    out = tmp_path / "out"
    process = subprocess.Popen(["make", "--no-print-directory", "-C", str(ROOT), "report", f"RUNS={manifest}",
                                f"OUT={out}"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                               env=_env())
    deadline = time.time() + 120
    while not (out / ".build" / "logs" / "r" / "01_static_bias.log").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    process.send_signal(signal.SIGKILL)  # make only: its children are orphaned
    _, err = process.communicate()
    time.sleep(8.0)
    leftover = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(str(out).encode() in a for a in argv):
            leftover.append(b" ".join(argv))
    assert leftover == [], leftover
    assert not (out / "r" / "01_static_bias.html").exists(), "the orphaned build did not go on to finish the chapter"
    rerun = _make(manifest, out)
    assert rerun.returncode == 0 and (out / "r" / "01_static_bias.html").is_file(), rerun.stderr


@pytest.mark.notebook
def test_a_script_title_is_text_in_the_chapter_page(tmp_path, monkeypatch):
    title = "<script>alert(0)</script>"
    manifest = _project(tmp_path, _run_entry("r", extra=f'title = "{title}"\nnotes = "<img src=x onerror=alert(1)> '
                                                        '*bold* [link](javascript:alert(2))"\n'))
    csv = tmp_path / "run.csv"
    csv.write_text(csv.read_text() + "123.0,0.1")  # a truncated last line: a warning with the file's path
    monkeypatch.chdir(ROOT)
    assert execute.run_chapter(manifest, tmp_path / "out", "r", "01_static_bias")
    page = (tmp_path / "out" / "r" / "01_static_bias.html").read_text()
    assert "<script>alert(0)" not in page and "&lt;script&gt;alert(0)&lt;/script&gt;" in page
    assert "<img src=x" not in page and "&lt;img src=x onerror=alert(1)&gt; *bold* [link](javascript:alert(2))" in page
    assert 'href="javascript' not in page
    (warning,) = json.loads((tmp_path / "out" / "r" / "metrics" / "01_static_bias.json").read_text())["input_warnings"]
    assert warning.startswith(f"{csv} line 402: truncated last line dropped"), \
        "paths as the build names them, not from notebooks/"


def test_a_report_folder_that_cannot_be_written_is_one_line(tmp_path, monkeypatch, capsys):
    manifest = _project(tmp_path, _run_entry("r"))
    out = tmp_path / "out"
    real_mkdir = Path.mkdir

    def read_only(self, *args, **kwargs):
        if str(self).startswith(str(out)):
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", read_only)
    assert not execute.run_chapter(manifest, out, "r", "01_static_bias")
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("FAILED r/01_static_bias: OSError: [Errno 30] Read-only file system")
    assert "choose a writable OUT=" in line and "the full traceback is in" in line
