"""The build's last line: how many runs (and lots) were built, failed or not built, and the build's exit code."""

from __future__ import annotations

import sys
from pathlib import Path

from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.pipeline.fleet import lot_summary
from imuchar_helpers.pipeline.paths import display_path
from imuchar_helpers.pipeline.records import read_status


def summary(runs_path: Path, out_root: Path) -> int:
    """Print what was built and failed; 1 if anything failed, else 0."""
    runs = load_manifest(runs_path)
    built = failed = skipped = 0
    for run in runs:
        states = [read_status(out_root / run.id, chapter)["status"] for chapter in run.chapters]
        if states and read_status(out_root / run.id, "metrics")["status"] in ("failed", "stale"):
            states.append("failed")
        if not states:
            skipped += 1
        elif "failed" in states:
            failed += 1
        elif all(s == "ok" for s in states):
            built += 1
        else:
            skipped += 1
    lots_line, lots_failed = lot_summary(runs, out_root)
    print(f"report: {built} run(s) built, {failed} failed, {skipped} not built{lots_line}; "
          f"open {display_path(out_root / 'index.html')}")
    sys.stdout.flush()
    return 1 if failed or lots_failed else 0
