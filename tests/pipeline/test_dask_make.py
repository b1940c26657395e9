"""Dask the way docs/scaling.md writes it: DASK and SCHEDULER on the make command line, documented values only.

The fast tests check :func:`distributed.settings`; those marked ``slow`` run ``make report`` (with a stand-in
for the plan's make where no chapter should run); the one also marked ``notebook`` builds a run on a local
cluster and compares it byte for byte with the plain build, then checks a second Dask build skips it.
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import textwrap
from pathlib import Path

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.pipeline import distributed

from conftest import ROOT, SIMPLE_LAYOUT, write_simple_csv

_NAMES = ("DASK", "SCHEDULER", "DASK_WORKERS", "IMUCHAR_DASK", "IMUCHAR_SCHEDULER", "IMUCHAR_DASK_WORKERS")


@pytest.fixture
def clean_env(monkeypatch):
    for name in _NAMES:
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


@pytest.mark.parametrize("value", ["", "0", "off", "no", "OFF"])
def test_dask_off_values_never_start_a_cluster(clean_env, value):
    clean_env.setenv("IMUCHAR_DASK", value)
    assert distributed.settings() == distributed.DaskSettings(False, False, None, 2)


def test_dask_local_and_a_scheduler_and_the_workers(clean_env):
    clean_env.setenv("IMUCHAR_DASK", "local")
    clean_env.setenv("IMUCHAR_DASK_WORKERS", "3")
    assert distributed.settings() == distributed.DaskSettings(True, True, None, 3)
    clean_env.delenv("IMUCHAR_DASK")
    clean_env.setenv("IMUCHAR_SCHEDULER", "tcp://head:8786")
    assert distributed.settings() == distributed.DaskSettings(True, False, "tcp://head:8786", 3)
    clean_env.delenv("IMUCHAR_SCHEDULER")
    clean_env.setenv("SCHEDULER", "tls://head:8786")  # a build run by hand, without make
    assert distributed.settings().scheduler == "tls://head:8786"


@pytest.mark.parametrize("names, match", [
    ({"IMUCHAR_DASK": "1"}, "DASK='1' is not a value DASK takes: give DASK=local"),
    ({"IMUCHAR_DASK": "yes"}, "DASK='yes' is not a value DASK takes"),
    ({"IMUCHAR_DASK": "local", "IMUCHAR_DASK_WORKERS": "0"}, "DASK_WORKERS='0' is not a whole number"),
    ({"IMUCHAR_DASK": "local", "IMUCHAR_DASK_WORKERS": "two"}, "DASK_WORKERS='two'"),
    ({"IMUCHAR_SCHEDULER": "head:8786"}, "SCHEDULER='head:8786' is not a Dask scheduler address"),
    ({"IMUCHAR_SCHEDULER": "tcp://h:1; rm -rf x"}, "is not a Dask scheduler address"),
    ({"IMUCHAR_DASK": "local", "IMUCHAR_SCHEDULER": "tcp://h:1"}, "ask for two clusters"),
    ({"IMUCHAR_DASK": "0", "IMUCHAR_SCHEDULER": "tcp://h:1"}, "disagree"),
])
def test_undocumented_values_are_one_line(clean_env, names, match):
    for name, value in names.items():
        clean_env.setenv(name, value)
    with pytest.raises(ImucharError, match=match) as caught:
        distributed.settings()
    assert "\n" not in str(caught.value)


# ---------------------------------------------------------------------------------------------------------------
# Slow: through make


def _env() -> dict:
    return {k: v for k, v in os.environ.items()
            if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES", "JOBS", "IMUCHAR_JOBS", *_NAMES)}


def _manifest(tmp_path: Path, n: int = 400) -> Path:
    write_simple_csv(tmp_path / "run.csv", n=n)
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "r"\ncsv = "run.csv"\nlayout = "simple.toml"\nkind = "static"\n'
                        'chapters = ["01_static_bias"]\n')
    return manifest


def _make(tmp_path: Path, out: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "report", f"RUNS={tmp_path / 'runs.toml'}",
                           f"OUT={out}", *args], capture_output=True, text=True, env=_env(), timeout=timeout)


@pytest.mark.slow
def test_the_make_command_line_reaches_the_build_verbatim(tmp_path):
    _manifest(tmp_path)
    fake = tmp_path / "fake-make"
    fake.write_text("#!/bin/sh\ntouch \"$FAKE_RECORD\"\n")
    fake.chmod(0o755)
    result = _make(tmp_path, tmp_path / "out", "DASK=local", "DASK_WORKERS=0")
    assert result.returncode == 2 and "error: DASK_WORKERS='0' is not a whole number" in result.stderr, result.stderr
    hostile = "$(shell touch pwned-dask) `touch pwned-tick`"
    result = _make(tmp_path, tmp_path / "out", f"DASK={hostile}")
    assert result.returncode == 2 and f"error: DASK={hostile!r} is not a value DASK takes" in result.stderr
    result = _make(tmp_path, tmp_path / "out", "SCHEDULER=nowhere")
    assert result.returncode == 2 and "error: SCHEDULER='nowhere' is not a Dask scheduler address" in result.stderr
    assert not list(ROOT.glob("pwned*")) and not list(tmp_path.glob("pwned*"))
    record = tmp_path / "called"
    env_make = [f"MAKE={fake}"]
    result = subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "report",
                             f"RUNS={tmp_path / 'runs.toml'}", f"OUT={tmp_path / 'out'}", "DASK=0", *env_make],
                            capture_output=True, text=True,
                            env=_env() | {"FAKE_RECORD": str(record)}, timeout=300)
    assert record.is_file() and "dask" not in result.stderr.lower(), "DASK=0 is the plain build: the plan's make runs"


@pytest.mark.slow
@pytest.mark.notebook
def test_make_report_dask_local_builds_the_plain_builds_bytes_and_skips_what_is_up_to_date(tmp_path):
    _manifest(tmp_path, n=2000)
    plain, dask = tmp_path / "plain", tmp_path / "out"  # the same OUT for both builds: pages name their folder
    first = _make(tmp_path, dask, "JOBS=1", timeout=600)
    assert first.returncode == 0, first.stderr
    dask.rename(plain)
    second = _make(tmp_path, dask, "DASK=local", "DASK_WORKERS=1", timeout=600)
    assert second.returncode == 0, second.stderr
    assert ("dask   a local cluster of 1 worker process(es)" in second.stderr
            and "[1/1] r/01_static_bias ok" in second.stderr)
    # Every file but the executed notebooks, which carry papermill's run times (two plain builds differ there too).
    compared = [p.relative_to(plain) for p in sorted(plain.rglob("*"))
                if p.is_file() and not {".build", ".cache"} & set(p.relative_to(plain).parts) and p.suffix != ".ipynb"]
    assert {Path("index.html"), Path("r/metrics.json"), Path("r/01_static_bias.html")} <= set(compared)
    _, mismatch, errors = filecmp.cmpfiles(plain, dask, [str(p) for p in compared], shallow=False)
    assert mismatch == [] and errors == []
    index = (dask / "index.html").stat()
    again = _make(tmp_path, dask, "DASK=local", "DASK_WORKERS=1", timeout=600)
    assert again.returncode == 0 and "dask   0 chapter(s) out of date; nothing to build" in again.stderr, again.stderr
    assert "running r/01_static_bias" not in again.stderr
    assert (dask / "index.html").stat().st_mtime_ns == index.st_mtime_ns, "nothing changed: the index is not rewritten"


@pytest.mark.slow
@pytest.mark.notebook
def test_killing_make_stops_a_dask_build_and_it_writes_no_index(tmp_path):
    import signal
    import time

    _manifest(tmp_path, n=20_000)
    out = tmp_path / "out"
    log = open(tmp_path / "log", "w")
    make = subprocess.Popen(["make", "--no-print-directory", "-C", str(ROOT), "report",
                             f"RUNS={tmp_path / 'runs.toml'}", f"OUT={out}", "DASK=local", "DASK_WORKERS=1"],
                            stdout=log, stderr=subprocess.STDOUT,
                            env=_env(), start_new_session=True)
    deadline = time.monotonic() + 300
    while "running r/01_static_bias" not in (tmp_path / "log").read_text() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)
    os.kill(make.pid, signal.SIGKILL)
    make.wait()

    def builds() -> list[str]:  # the build, its cluster and kernels of this OUT (their environment names it)
        found = []
        for pid in subprocess.run(["pgrep", "-f", "imuchar_helpers|spawn_main|ipykernel_launcher"], capture_output=True,
                                  text=True).stdout.split():
            try:
                if f"IMUCHAR_OUT={out}".encode() in Path(f"/proc/{pid}/environ").read_bytes():
                    found.append(pid)
            except OSError:
                pass
        return found

    deadline = time.monotonic() + 20
    while builds() and time.monotonic() < deadline:
        time.sleep(0.2)
    text = (tmp_path / "log").read_text()
    assert "stopping: the make that started this build is gone" in text, text
    assert builds() == [], "the build and its cluster are gone within 20 s"
    assert not (out / "index.html").exists(), "an orphaned build never rewrites the index"
