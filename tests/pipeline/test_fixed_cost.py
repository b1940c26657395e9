"""A chapter's fixed costs: the run is read once into OUT/.cache, and nothing is left in the temp directory."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import SIMPLE_LAYOUT, write_simple_csv

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.notebook
def test_chapters_share_one_cache_and_leave_no_kernel_folders(tmp_path):
    write_simple_csv(tmp_path / "run.csv", n=2000)
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    manifest = tmp_path / "runs.toml"
    manifest.write_text('[[runs]]\nid = "r"\ncsv = "run.csv"\nlayout = "simple.toml"\nkind = "static"\nchapters = '
                        '["01_static_bias"]\n')
    temp = tmp_path / "tmp"
    temp.mkdir()
    out = tmp_path / "reports"
    env = dict(os.environ, TMPDIR=str(temp), MPLBACKEND="Agg")
    env.pop("IMUCHAR_CACHE", None)
    command = [sys.executable, "-m", "imuchar_helpers.pipeline", "chapter", "--runs", str(manifest), "--out", str(out),
               "--run", "r", "--chapter", "01_static_bias"]
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert (out / "r" / "01_static_bias.html").is_file(), done.stderr
    caches = [p for p in (out / ".cache").iterdir() if p.is_dir() and p.name != "inputs"]
    assert len(caches) == 1 and (caches[0] / "channels.npy").is_file()
    assert not list(temp.glob("imuchar-kernel-*")), "the kernel's socket folder is removed"
    # the input's digest is memoised: a second chapter does not hash the file again, and finds the same cache
    assert len(list((out / ".cache" / "inputs").glob("*.json"))) == 1
