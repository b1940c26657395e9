"""How many chapters `make report` runs at once: JOBS, the caller's -j, else the machine's cores.

The fast tests call the launcher's choice (:func:`~imuchar_helpers.pipeline.jobs.make_jobs`); those marked ``slow`` run
``make report`` with a stand-in for the plan's make that records how it was called.
"""

from __future__ import annotations

import os
import subprocess
import textwrap
from pathlib import Path

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.pipeline.jobs import default_jobs, make_jobs

from conftest import ROOT


def test_no_j_and_no_jobs_runs_one_chapter_per_core():
    jobs = make_jobs("", None, cpus=3)
    assert jobs.arguments == ("-j3",) and jobs.jobs == 3 and not jobs.jobserver and jobs.makeflags == ""
    assert "3 cores" in jobs.why and "JOBS=1" in jobs.why
    assert make_jobs("s", "", cpus=2).arguments == ("-j2",)  # an empty JOBS is no JOBS
    assert make_jobs("", None).jobs == default_jobs() >= 1


@pytest.mark.parametrize("value, n", [("1", 1), ("4", 4), (" 2 ", 2)])
def test_jobs_sets_the_number_over_the_callers_j(value, n):
    jobs = make_jobs("ks -j8 --jobserver-auth=3,4 -- RUNS=x", value, cpus=2)
    assert jobs.arguments == (f"-j{n}",) and jobs.jobs == n
    assert not jobs.jobserver and jobs.makeflags == "ks"  # the caller's slots are not shared, its -j8 not passed on


def test_the_callers_j_is_respected():
    serial = make_jobs(" -j1", None, cpus=2)
    assert serial.arguments == () and serial.makeflags == "-j1" and serial.jobs == 1  # make -j1 report: serial
    shared = make_jobs("s -j4 --jobserver-auth=3,4", None, cpus=2)
    assert shared.arguments == () and shared.jobserver and shared.jobs == 4
    assert shared.makeflags == "s -j4 --jobserver-auth=3,4"
    unlimited = make_jobs(" -j", None, cpus=2)
    assert unlimited.arguments == () and unlimited.jobs is None
    closed = make_jobs(" -j4 --jobserver-auth=3,4", None, cpus=2, jobserver_open=False)
    assert closed.arguments == ("-j4",) and not closed.jobserver and closed.makeflags == ""
    fifo = make_jobs(" -j4 --jobserver-auth=fifo:/tmp/GMfifo1", None, cpus=2, jobserver_open=False)  # GNU make 4.4
    assert fifo.arguments == () and fifo.jobserver and fifo.makeflags == "-j4 --jobserver-auth=fifo:/tmp/GMfifo1"
    assert make_jobs("s -- RUNS=-j1", None, cpus=2).arguments == ("-j2",)  # a variable's text is not a flag


@pytest.mark.parametrize("value", ["0", "-2", "abc", "2.5", "1e3", "٣", "$(shell touch pwned)", "2 3"])
def test_an_invalid_jobs_is_one_clear_line(value):
    with pytest.raises(ImucharError) as caught:
        make_jobs("", value, cpus=2)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"JOBS={value!r} is not a positive whole number")
    assert "JOBS=1 for a serial build" in message


# ---------------------------------------------------------------------------------------------------------------
# Slow: through make, with a stand-in for the plan's make


FAKE_MAKE = """#!/bin/sh
printf '%s\\n' "$MAKEFLAGS" "$@" > "$FAKE_MAKE_RECORD"
"""


def _env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES",
                                                             "JOBS",
                                                                "IMUCHAR_JOBS")}


def _report(tmp_path: Path, *args: str) -> tuple[subprocess.CompletedProcess, list[str]]:
    """``make <args> report`` with the plan's make replaced by a script that records its MAKEFLAGS and arguments."""
    (tmp_path / "runs.toml").write_text(textwrap.dedent("""
        [[runs]]
        id = "r"
        csv = "run.csv"
        layout = "simple.toml"
        kind = "static"
    """))
    fake = tmp_path / "fake-make"
    fake.write_text(FAKE_MAKE)
    fake.chmod(0o755)
    record = tmp_path / "record.txt"
    record.unlink(missing_ok=True)
    env = _env() | {"FAKE_MAKE_RECORD": str(record)}
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), *args, "report",
                             f"RUNS={tmp_path / 'runs.toml'}", f"OUT={tmp_path / 'out'}", f"MAKE={fake}"],
                            capture_output=True, text=True, env=env, timeout=300)
    return result, record.read_text().splitlines() if record.is_file() else []


@pytest.mark.slow
def test_make_report_chooses_its_jobs(tmp_path):
    result, called = _report(tmp_path)
    cores = default_jobs()
    assert f"-j{cores}" in called[1:], (result.stderr, called)
    assert f"jobs   {cores} chapter(s) at a time (the machine's {cores} cores" in result.stderr
    result, called = _report(tmp_path, "JOBS=1")
    assert "-j1" in called[1:] and f"-j{cores}" not in called[1:]
    result, called = _report(tmp_path, "-j1")
    assert "-j1" in called[0].split() and not [a for a in called[1:] if a.startswith("-j")]
    result, called = _report(tmp_path, "-j3")
    assert ("-j3" in called[0].split() and "--jobserver-auth" in called[0]
            and not [a for a in called[1:] if a.startswith("-j")])


@pytest.mark.slow
def test_make_report_with_an_invalid_jobs_fails_in_one_line(tmp_path):
    result, called = _report(tmp_path, "JOBS=two")
    assert result.returncode != 0 and called == []
    errors = [line for line in (result.stdout + result.stderr).splitlines() if line.startswith("error:")]
    assert errors == ["error: JOBS='two' is not a positive whole number of chapters to run at once; give e.g. JOBS=2, "
                      f"JOBS=1 for a serial build, or leave JOBS out to use the machine's {default_jobs()} cores"]
    assert "Traceback" not in result.stdout + result.stderr
    hostile = "$(shell touch pwned-jobs) `touch pwned-tick`"
    result, called = _report(tmp_path, f"JOBS={hostile}")
    assert (result.returncode != 0 and called == []
            and f"error: JOBS={hostile!r} is not a positive whole number" in result.stderr)
    # the text reached the build verbatim, unexpanded
    assert not list(ROOT.glob("pwned*")) and not list(tmp_path.glob("pwned*"))
    help_text = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "help", f"JOBS={hostile}"],
                               capture_output=True, text=True, env=_env(), timeout=60).stdout
    assert f"JOBS={hostile} (chapters" in help_text and not list(ROOT.glob("pwned*"))
