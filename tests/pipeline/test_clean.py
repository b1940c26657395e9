"""``make clean`` deletes only a report folder the build made: never the project, its parents, HOME or an unmarked
folder.

Each case runs the real Makefile recipe in a scratch copy of the project (its Makefile and its
package), with HOME pointed at a scratch home, and checks that nothing outside the marked
report folder is gone.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io import out_folder

from conftest import ROOT


@pytest.fixture
def scratch(tmp_path) -> Path:
    """A copy of the project (Makefile and package) inside a scratch HOME, with a file in each protected folder."""
    home = tmp_path / "home"
    project = home / "work" / "imuchar"
    shutil.copytree(ROOT / "imuchar_helpers", project / "imuchar_helpers",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "Makefile", project / "Makefile")
    (project / ".git").mkdir()
    (project / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (project / "data").mkdir()
    (project / "data" / "runs.toml").write_text("# the user's manifest\n")
    (home / "notes.txt").write_text("the user's own file\n")
    (home / "work" / "keep.txt").write_text("a parent's file\n")
    (tmp_path / "stranger").mkdir()
    (tmp_path / "stranger" / "thesis.pdf").write_text("somebody's folder\n")
    return project


def _clean(project: Path, out: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}
    env["HOME"] = str(project.parents[1])
    # The scratch copy has no .venv: the recipe falls back to PYTHON, here this interpreter.
    return subprocess.run(["make", "--no-print-directory", "-C", str(project), "clean", f"OUT={out}",
                           f"PYTHON={os.sys.executable}"], capture_output=True, text=True, env=env, timeout=60)


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


@pytest.mark.parametrize("which", ["project", "project-relative", "parent", "grandparent", "home", "home-tilde",
                                   "root", "data", "stranger", "link-to-report"])
@pytest.mark.slow
def test_make_clean_refuses_every_folder_the_build_did_not_make(scratch, which):
    project = scratch
    home = project.parents[1]
    report = project / "reports"
    report.mkdir()
    (report / out_folder.MARKER).write_text("made by a build\n")
    (project / "link").symlink_to(report)
    out = {"project": str(project), "project-relative": ".", "parent": str(project.parent),
           "grandparent": "..", "home": str(home), "home-tilde": "~", "root": "/", "data": "data",
           "stranger": str(project.parents[2] / "stranger"), "link-to-report": "link"}[which]
    before = _files(project.parents[2])
    result = _clean(project, out)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = [line for line in result.stdout.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "OUT=" in lines[0], result.stdout
    assert _files(project.parents[2]) == before  # nothing deleted anywhere


def test_make_clean_removes_a_marked_report_folder_and_nothing_else(scratch):
    project = scratch
    report = project / "reports" / "mine"
    out_folder.mark_out(report)
    (report / "index.html").write_text("<html></html>")
    before = {f for f in _files(project) if not f.startswith("reports/mine")}
    result = _clean(project, "reports/mine")
    assert result.returncode == 0, result.stdout + result.stderr
    assert not report.exists() and (project / "reports").is_dir()
    assert before <= _files(project)
    again = _clean(project, "reports/mine")  # nothing left to remove: still fine
    assert again.returncode == 0 and "nothing to remove" in again.stdout


def test_an_earlier_builds_report_folder_is_still_recognised(tmp_path):
    legacy = tmp_path / "reports"
    (legacy / ".build").mkdir(parents=True)
    (legacy / ".build" / "plan.mk").write_text("all:\n")
    assert out_folder.is_marked(legacy)
    assert out_folder.clean(str(legacy)).startswith("clean  removed")
    assert not legacy.exists()


def test_a_build_refuses_a_folder_with_files_it_did_not_make(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "paper.tex").write_text("x")
    with pytest.raises(ImucharError, match="no build made"):
        out_folder.mark_out(tmp_path / "mine")
    assert not (tmp_path / "mine" / out_folder.MARKER).exists()
    out_folder.mark_out(tmp_path / "new")  # a new folder is fine
    (tmp_path / "empty").mkdir()
    out_folder.mark_out(tmp_path / "empty")  # and so is an empty one
    (tmp_path / "old" / ".build").mkdir(parents=True)  # and an earlier build's folder
    (tmp_path / "old" / ".build" / "plan.mk").write_text("all:\n")
    out_folder.mark_out(tmp_path / "old")
    assert all(out_folder.is_marked(tmp_path / name) for name in ("new", "empty", "old"))
