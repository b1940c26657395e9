"""No stale number, faults that stay where they start, a front page that survives one bad run (no notebook runs here).

Chapters are stood in for by the files a built chapter leaves (status, page, metrics, exports), so these tests
exercise the build's bookkeeping: withdrawal of a failed chapter's outputs, the merge's one-input rule, the stamps
the plan trusts, the merge that never stops the plan, the front page's error rows and its no-op.
"""

from __future__ import annotations

import html
import json
import os
import textwrap
from pathlib import Path

import pytest

from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.outputs import atomic_write_text, canonical_json, sha256_file
from imuchar_helpers.metrics import FORMAT_VERSION
from imuchar_helpers.pipeline import freshness, kernels, records
from imuchar_helpers.pipeline.paths import done_stamp, inputs_stamp
from imuchar_helpers.pipeline.plan import plan
from imuchar_helpers.pipeline.records import read_status, write_status
from imuchar_helpers.pipeline.report import merge_metrics, write_index
from imuchar_helpers.pipeline.summary import summary

from conftest import ROOT, SIMPLE_LAYOUT, write_simple_csv

CHAPTERS = ("01_static_bias", "02_allan_variance")


@pytest.fixture
def three(tmp_path):
    """Three runs a, b, c of two chapters each, with a planned OUT."""
    (tmp_path / "simple.toml").write_text(textwrap.dedent(SIMPLE_LAYOUT))
    text = ""
    for run in "abc":
        write_simple_csv(tmp_path / f"{run}.csv", n=200, seed=ord(run))
        text += (f'[[runs]]\nid = "{run}"\ncsv = "{run}.csv"\nlayout = "simple.toml"\nkind = "static"\n'
                 f'chapters = {json.dumps(list(CHAPTERS))}\n')
    manifest = tmp_path / "runs.toml"
    manifest.write_text(text)
    out = tmp_path / "out"
    plan(manifest, out)
    return manifest, out


def _built(out: Path, run: str, chapter: str, *, sha256: str, bias: float = 0.5, exports=("exports/imu_imu.yaml",)):
    """What a successful chapter leaves: its page, notebook, metrics, a table, exports, status and done stamp."""
    run_dir = out / run
    placed = [f"{chapter}.html", f"{chapter}.ipynb", f"metrics/{chapter}.json", f"tables/{chapter}_t.csv", *exports]
    for relative in placed:
        atomic_write_text(run_dir / relative, f"{chapter} of {sha256[:8]}\n")
    key = "bias_deg_s" if chapter == CHAPTERS[0] else "std_deg_s"
    atomic_write_text(run_dir / "metrics" / f"{chapter}.json", canonical_json(
        {"format_version": FORMAT_VERSION, "source": {"sha256": sha256},
         "devices": {"imu": {"gyro": {"x": {key: bias}}}}}))
    records.record_outputs(run_dir, chapter, placed)
    write_status(run_dir, chapter, "ok")
    atomic_write_text(done_stamp(out, run, chapter), inputs_stamp(out, run, chapter).read_text())


def _sha(manifest: Path, run: str) -> str:
    return sha256_file(manifest.parent / f"{run}.csv")


def test_a_failed_chapter_withdraws_its_page_numbers_and_exports(three):
    manifest, out = three
    _built(out, "a", CHAPTERS[0], sha256=_sha(manifest, "a"))
    assert records.withdraw(out / "a", CHAPTERS[0])
    assert not (out / "a" / f"{CHAPTERS[0]}.html").exists() and not (out / "a" / "exports" / "imu_imu.yaml").exists()
    assert (out / "a" / "stale" / CHAPTERS[0] / "exports" / "imu_imu.yaml").is_file()
    assert records.stale_page(out / "a", CHAPTERS[0]) is not None
    write_status(out / "a", CHAPTERS[0], "failed", "a.csv line 5: not a number")
    merged = merge_metrics(load_manifest(manifest)[0], out / "a")
    assert "devices" not in merged, "a failed chapter's numbers never reach metrics.json"
    page = write_index(load_manifest(manifest), out).read_text()
    assert "<s><a href=\"a/stale/01_static_bias/01_static_bias.html\">last good page</a></s>" in page
    assert "withdrawn" in page and "✘ failed" in page
    # The next success removes the stale copy, and what its previous build wrote but this one did not.
    _built(out, "a", CHAPTERS[0], sha256=_sha(manifest, "a"), exports=("exports/imu_imu.yaml",))
    _built(out, "a", CHAPTERS[0], sha256=_sha(manifest, "a"), exports=())
    assert not (out / "a" / "stale").exists() and not (out / "a" / "exports" / "imu_imu.yaml").exists()


def test_the_merge_keeps_only_chapters_of_the_current_input_and_marks_the_run_for_a_rebuild(three):
    manifest, out = three
    current = _sha(manifest, "a")
    _built(out, "a", CHAPTERS[0], sha256="0" * 64, bias=16.55)  # chapter 1 read the recording's old bytes
    _built(out, "a", CHAPTERS[1], sha256=current)
    assert not freshness.merge(manifest, out, "a")
    metrics = json.loads((out / "a" / "metrics.json").read_text())
    assert metrics["chapters"][CHAPTERS[0]] == "stale" and metrics["source"]["sha256"] == current
    assert "bias_deg_s" not in metrics["devices"]["imu"]["gyro"]["x"], "the old bytes' bias is not beside the new std"
    assert not done_stamp(out, "a", CHAPTERS[0]).exists(), "the stale chapter is built again"
    assert (not (out / "a" / f"{CHAPTERS[0]}.html").exists()
            and (out / "a" / "stale" / CHAPTERS[0] / f"{CHAPTERS[0]}.html").is_file())
    assert read_status(out / "a", CHAPTERS[0])["status"] == "stale"
    assert freshness.inconsistent_runs(out) == ["a"] and read_status(out / "a", "metrics")["status"] == "stale"
    page = write_index(load_manifest(manifest), out).read_text()
    assert "stale" in page and "inconsistent" in page
    _built(out, "a", CHAPTERS[0], sha256=current, bias=-0.115)
    assert freshness.merge(manifest, out, "a") and freshness.inconsistent_runs(out) == []
    assert json.loads((out / "a" / "metrics.json").read_text())["devices"]["imu"]["gyro"]["x"]["bias_deg_s"] == -0.115


def test_an_unreadable_layout_fails_only_its_runs_merge(three, monkeypatch, capsys):
    manifest, out = three
    (manifest.parent / "b.toml").write_text((manifest.parent / "simple.toml").read_text())
    manifest.write_text(manifest.read_text().replace('csv = "b.csv"\nlayout = "simple.toml"', 'csv = "b.csv"\nlayout = '
                                                                                              '"b.toml"'))
    plan(manifest, out)
    for run in "abc":
        for chapter in CHAPTERS:
            _built(out, run, chapter, sha256=_sha(manifest, run))
    from imuchar_helpers.pipeline import report

    real = report.sha256_file

    def unreadable(path, *args, **kwargs):  # as a non-root user with chmod 000 b.toml
        if Path(path).name == "b.toml":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(report, "sha256_file", unreadable)
    results = {run: freshness.merge(manifest, out, run) for run in "abc"}
    assert results == {"a": True, "b": False, "c": True}
    line = [err_line for err_line in capsys.readouterr().err.splitlines()
            if err_line.startswith("FAILED b/metrics.json")]
    assert len(line) == 1 and "Permission denied" in line[0] and "make the file readable" in line[0]
    assert not done_stamp(out, "b", "metrics").exists(), "the merge is tried again by the next build"
    assert done_stamp(out, "a", "metrics").exists() and done_stamp(out, "c", "metrics").exists()
    page = write_index(load_manifest(manifest), out).read_text()
    assert "metrics.json not merged" in page and page.count('metrics.json</a>') == 2
    assert summary(manifest, out) == 1


def test_the_plan_rebuilds_a_deleted_run_folder_and_remerges_an_edited_metrics_file(three):
    manifest, out = three
    for run in "ab":
        for chapter in CHAPTERS:
            _built(out, run, chapter, sha256=_sha(manifest, run))
        assert freshness.merge(manifest, out, run)
    import shutil

    shutil.rmtree(out / "a")
    (out / "b" / "metrics.json").write_text((out / "b" / "metrics.json").read_text().replace("0.5", "NaN"))
    plan(manifest, out)
    assert not any(done_stamp(out, "a", c).exists() for c in (*CHAPTERS, "metrics")), "a deleted run is rebuilt"
    assert all(done_stamp(out, "b", c).exists() for c in CHAPTERS), "b's chapters are still good"
    assert not done_stamp(out, "b", "metrics").exists(), "b's edited metrics.json is merged again"


@pytest.mark.parametrize("damage, expected", [
    (lambda text: text.replace('"std_deg_s": 0.5', '"std_deg_s": NaN'), "not valid JSON"),
    (lambda text: text.replace(f'"format_version": {FORMAT_VERSION}', '"format_version": 99'), "format_version 99"),
    (lambda text: text.replace('"std_deg_s"', '"std_deg_s_typo"'), "std_deg_s_typo"),
    (lambda text: text.replace('"run_id": "b"', '"run_id": "a"'), "names run 'a', not 'b'"),
])
@pytest.mark.slow
def test_one_bad_metrics_file_is_an_error_row_and_the_index_is_always_rewritten(three, damage, expected):
    manifest, out = three
    for run in "abc":
        for chapter in CHAPTERS:
            _built(out, run, chapter, sha256=_sha(manifest, run))
        assert freshness.merge(manifest, out, run)
    runs = load_manifest(manifest)
    freshness.front_page(runs, out)
    path = out / "b" / "metrics.json"
    path.write_text(damage(path.read_text()))
    page = freshness.front_page(runs, out).read_text()
    assert "metrics.json not shown" in page and html.escape(expected) in page
    assert page.count('href="a/metrics.json"') == 1 and page.count('href="c/metrics.json"') == 1
    assert "rebuild the run (make report)" in page or "run make report again" in page
    plan(manifest, out)  # and that advice works: the plan merges b again
    assert not done_stamp(out, "b", "metrics").exists()
    assert freshness.merge(manifest, out, "b")
    assert "metrics.json not shown" not in freshness.front_page(runs, out).read_text()


def test_a_damaged_chapter_file_is_left_out_and_built_again(three):
    manifest, out = three
    for chapter in CHAPTERS:
        _built(out, "a", chapter, sha256=_sha(manifest, "a"))
    (out / "a" / "metrics" / f"{CHAPTERS[1]}.json").write_text('{"format_version": 99}')
    assert not freshness.merge(manifest, out, "a")
    assert json.loads((out / "a" / "metrics.json").read_text())["chapters"][CHAPTERS[1]] == "stale"
    assert not done_stamp(out, "a", CHAPTERS[1]).exists()


def test_a_no_op_front_page_rewrites_nothing_and_a_change_rewrites_it(three):
    manifest, out = three
    for chapter in CHAPTERS:
        _built(out, "a", chapter, sha256=_sha(manifest, "a"))
    assert freshness.merge(manifest, out, "a")
    runs = load_manifest(manifest)
    index = freshness.front_page(runs, out)
    before = index.stat()
    freshness.front_page(runs, out)
    after = index.stat()
    assert (before.st_mtime_ns, before.st_ino) == (after.st_mtime_ns, after.st_ino), "same bytes: not rewritten"
    write_status(out / "c", CHAPTERS[0], "failed", "c.csv line 3: a reason")
    assert "c.csv line 3: a reason" in freshness.front_page(runs, out).read_text()
    assert index.stat().st_ino != after.st_ino


def test_leftovers_of_killed_chapters_are_removed_at_the_start_of_a_build(three, tmp_path, monkeypatch):
    import subprocess
    import sys

    manifest, out = three
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True).stdout)
    gone = tmp_path / "tmp" / f"{kernels.KERNEL_PREFIX}{dead}-abc"
    mine = Path(kernels.kernel_folder())
    gone.mkdir()
    (gone / "kernel.json").write_text("{}")
    (out / "a" / ".staging" / CHAPTERS[0]).mkdir(parents=True)
    removed = freshness.clean_leftovers(out, load_manifest(manifest))
    assert gone in removed and not gone.exists() and mine.is_dir(), "a live process's kernel folder is kept"
    assert not (out / "a" / ".staging").exists()
    assert mine.parent == tmp_path / "tmp" and mine.name.startswith(f"{kernels.KERNEL_PREFIX}{os.getpid()}-")


def test_replacing_the_mcap_inside_a_ros2_bag_folder_changes_its_chapters_stamps(tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 5\n")
    (bag / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"first recording")
    manifest = tmp_path / "runs.toml"
    manifest.write_text(f'[[runs]]\nid = "bag"\ncsv = "bag"\nlayout = "{ROOT / "data/layouts/ros_imu.toml"}"\n'
                        'kind = "static"\nchapters = ["01_static_bias"]\n')
    out = tmp_path / "out"
    plan(manifest, out)
    stamp = inputs_stamp(out, "bag", "01_static_bias")
    first = stamp.read_text()
    plan(manifest, out)
    assert stamp.read_text() == first, "an unchanged folder keeps its digest"
    (bag / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"other recording")
    plan(manifest, out)
    assert stamp.read_text() != first, "a changed .mcap inside the folder rebuilds the chapter"
