"""Faults: readers only ever raise the project's error, outputs are atomic, a failed or killed build loses nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io import outputs
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.lvm import read_lvm
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.pipeline.execute import run_chapter
from imuchar_helpers.pipeline.report import write_index

from conftest import ROOT, SIMPLE_LAYOUT


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(
    st.binary(max_size=400),
    st.text(alphabet="0123456789.,-+eE\n\r\t ;#naif", max_size=400).map(str.encode),
))
def test_readers_raise_only_the_projects_error_on_random_bytes(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    layout_path = folder / "l.toml"
    layout_path.write_text(textwrap.dedent(SIMPLE_LAYOUT))
    layout = load_layout(layout_path)
    for name in ("run.csv", "run.csv.gz", "run.lvm"):
        path = folder / name
        path.write_bytes(data)
        try:
            read_lvm(path) if name.endswith(".lvm") else read_run(path, layout)
        except ImucharError as exc:
            assert "\n" not in str(exc)


def test_atomic_write_leaves_the_old_file_when_the_rename_fails(tmp_path, monkeypatch):
    target = tmp_path / "metrics.json"
    outputs.atomic_write_text(target, "old\n")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(outputs.os, "replace", broken_replace)
    with pytest.raises(OSError):
        outputs.atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"], "no temporary file is left behind"


def _fixture(tmp_path, n=400):
    from conftest import write_simple_csv

    csv = tmp_path / "run.csv"
    write_simple_csv(csv, n=n)
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "r"\ncsv = "run.csv"\nlayout = "simple.toml"\nkind = "static"\nchapters = '
                        '["01_static_bias"]\n')
    return csv, manifest


@pytest.mark.notebook
def test_a_failed_rebuild_withdraws_the_last_good_report_and_the_index_says_failed(tmp_path):
    csv, manifest = _fixture(tmp_path)
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "r", "01_static_bias")
    page = (out / "r" / "01_static_bias.html").read_bytes()
    metrics = (out / "r" / "metrics" / "01_static_bias.json").read_bytes()
    tables = sorted(p.name for p in (out / "r" / "tables").iterdir())
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:50] + [lines[50].replace(",", ",x", 1)] + lines[51:]) + "\n")
    assert not run_chapter(manifest, out, "r", "01_static_bias")
    # Nothing of the old recording stays in place as if current: it is kept, withdrawn, under stale/.
    assert (not (out / "r" / "01_static_bias.html").exists()
            and not (out / "r" / "metrics" / "01_static_bias.json").exists())
    assert not any((out / "r" / "tables").glob("01_static_bias_*"))
    stale = out / "r" / "stale" / "01_static_bias"
    assert ((stale / "01_static_bias.html").read_bytes() == page
            and (stale / "metrics" / "01_static_bias.json").read_bytes() == metrics)
    assert sorted(p.name for p in (stale / "tables").iterdir()) == tables
    index = write_index(load_manifest(manifest), out).read_text()
    assert "✘ failed" in index and "line 51, column 2" in index, "the index shows the failure, not the stale success"
    assert "<s><a href=\"r/stale/01_static_bias/01_static_bias.html\">last good page</a></s>" in index
    assert not (out / "r" / ".staging").exists(), "a failed chapter leaves no staging folder"


@pytest.mark.notebook
def test_a_build_killed_midway_leaves_no_finished_looking_file(tmp_path):
    _, manifest = _fixture(tmp_path, n=20_000)
    out = tmp_path / "reports"
    command = [sys.executable, "-m", "imuchar_helpers.pipeline", "chapter", "--runs", str(manifest), "--out", str(out),
               "--run", "r", "--chapter", "01_static_bias"]
    process = subprocess.Popen(command, cwd=ROOT, stderr=subprocess.PIPE, text=True, start_new_session=True)
    assert "running r/01_static_bias" in process.stderr.readline()
    time.sleep(2.0)  # the kernel is up and executing cells
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert not (out / "r" / "01_static_bias.html").exists()
    assert not (out / "r" / "metrics" / "01_static_bias.json").exists(), "partial outputs stay in the staging folder"
    assert run_chapter(manifest, out, "r", "01_static_bias"), "the next build starts clean and succeeds"
    assert not (out / "r" / ".staging").exists()


@pytest.mark.notebook
def test_sigterm_leaves_no_kernel_folder_no_staging_and_no_kernel(tmp_path):
    _, manifest = _fixture(tmp_path, n=20_000)
    out = tmp_path / "reports"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    command = [sys.executable, "-m", "imuchar_helpers.pipeline", "chapter", "--runs", str(manifest), "--out", str(out),
               "--run", "r", "--chapter", "01_static_bias"]
    process = subprocess.Popen(command, cwd=ROOT, stderr=subprocess.PIPE, text=True,
                               env=os.environ | {"TMPDIR": str(tmp)})
    assert "running r/01_static_bias" in process.stderr.readline()
    deadline = time.monotonic() + 60
    while not list(tmp.glob("imuchar-kernel-*/kernel.json")) and time.monotonic() < deadline:
        time.sleep(0.1)
    folders = list(tmp.glob("imuchar-kernel-*"))
    assert folders and (out / "r" / ".staging").is_dir(), "the kernel is up"
    time.sleep(1.0)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=10) == 128 + signal.SIGTERM
    assert list(tmp.iterdir()) == [], "no imuchar-kernel-* folder nor kernel JSON file is left in TMPDIR"
    assert not (out / "r" / ".staging").exists()
    kernels = subprocess.run(["pgrep", "-f", str(folders[0])], capture_output=True, text=True).stdout.split()
    assert kernels == [], "the kernel was stopped with its chapter"
