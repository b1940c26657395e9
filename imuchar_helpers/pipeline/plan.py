"""The plan: ``OUT/.build/plan.mk``, the makefile the build runs, and every chapter's input-digest stamp.

Nothing from a manifest is ever pasted into a makefile or a shell command: the plan
(``OUT/.build/plan.mk``) names only files inside ``OUT/.build`` (run ids are checked
against :data:`~imuchar_helpers.io.manifest.RUN_ID_RULE`), and the manifest's and the
report folder's paths reach each recipe through ``OUT/.build/context.json``.

A chapter is rebuilt when the sha256 of its inputs (:func:`~imuchar_helpers.pipeline.digests.chapter_digest`)
changes: the plan rewrites ``.build/inputs/<run>/<chapter>.sha256`` only when that digest changes, and the
chapter's target ``.build/done/<run>/<chapter>.ok`` depends on it.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.out_folder import check_out
from imuchar_helpers.io.outputs import canonical_json
from imuchar_helpers.pipeline.digests import Digests, chapter_digest, helpers_digest
from imuchar_helpers.pipeline.execute import CHAPTER_NEEDS
from imuchar_helpers.pipeline.fleet import lot_rules
from imuchar_helpers.pipeline.freshness import untrusted_stamps
from imuchar_helpers.pipeline.paths import BUILD_DIR, build_dir, inputs_stamp, write_text_if_changed


def _make_quote(text: str) -> str:
    """``text`` as one shell word inside a makefile variable definition."""
    if "\n" in text or "\0" in text:
        raise ImucharError(f"{text!r} holds a line break or NUL; it cannot be passed to make")
    return shlex.quote(text).replace("$", "$$").replace("#", "\\#")


def plan(runs_path: Path, out_root: Path) -> Path:
    """Write ``OUT/.build/plan.mk``, the context file and every chapter's input-digest stamp; return the plan.

    The makefile names only files inside ``OUT/.build`` (run ids and chapter names, both
    checked); it is run from that folder.
    """
    out_root = check_out(out_root)
    runs = load_manifest(runs_path)
    folder = build_dir(out_root)
    folder.mkdir(parents=True, exist_ok=True)
    context = {"root": str(Path.cwd()), "runs": str(runs_path), "out": str(out_root)}
    write_text_if_changed(folder / "context.json", canonical_json(context))
    digests = Digests(folder / "digests.json")
    helpers = helpers_digest(digests)
    lines = [f"# Generated from the manifest by imuchar_helpers.pipeline plan; do not edit. Run from {BUILD_DIR}/.",
             f"PYTHON := {_make_quote(sys.executable)}", ""]
    merges = []
    for run in runs:
        untrusted_stamps(out_root, run, run.chapters)
        chapter_targets = []
        for chapter in run.chapters:
            stamp = inputs_stamp(out_root, run.id, chapter)
            write_text_if_changed(stamp, chapter_digest(run, chapter, digests, helpers) + "\n")
            target = f"done/{run.id}/{chapter}.ok"
            needs = " ".join(f"done/{run.id}/{dep}.ok" for dep in CHAPTER_NEEDS.get(chapter, ()) if dep in run.chapters)
            lines += [f"{target}: inputs/{run.id}/{chapter}.sha256 {needs}".rstrip(),
                      "\t@$(PYTHON) -m imuchar_helpers.pipeline chapter --context context.json "
                      f"--run {run.id} --chapter {chapter}"]
            chapter_targets.append(target)
        merge = f"done/{run.id}/metrics.ok"
        lines += [f"{merge}: {' '.join(chapter_targets)}",
                  f"\t@$(PYTHON) -m imuchar_helpers.pipeline merge --context context.json --run {run.id}"]
        merges.append(merge)
    lot_lines, lot_targets = lot_rules(runs, out_root, digests, helpers)
    lines += lot_lines
    lines += ["", f"all: {' '.join(merges + lot_targets)}", ".PHONY: all", ""]
    digests.save()
    path = folder / "plan.mk"
    write_text_if_changed(path, "\n".join(lines))
    return path
