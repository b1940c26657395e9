"""What of a report is current: runs built from one input, the stamps the plan trusts, the front page's no-op, no
leftovers (a failed chapter's withdrawn outputs are :mod:`imuchar_helpers.pipeline.records`').

* **One input per run.** The merge keeps only the chapters built from the run's input as it is now (the
  sha256 of the file, or of every file in a ROS 2 bag's folder); a chapter built from other bytes is left
  out of ``metrics.json``, its done stamp removed, and the run marked inconsistent, so the build runs the
  plan once more and the chapter is rebuilt.
* **What the plan trusts.** A done stamp whose chapter page, status or run folder is gone (a deleted
  ``OUT/<run>``), and a merge stamp whose ``metrics.json`` is missing, unreadable, against the metrics
  contract or naming another run, are removed before make runs, so ``make report`` rebuilds them.
* **No leftovers.** Staging folders of killed chapters, kernel socket folders of dead builds
  (``imuchar-kernel-<pid>-*`` in TMPDIR) and the read-once cache's temporaries are removed at the start of a
  build; a chapter stopped by SIGTERM removes its own.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from importlib import metadata
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.cache_store import Limits, clean, process_alive
from imuchar_helpers.io.manifest import Run, find_run, load_manifest
from imuchar_helpers.io.outputs import atomic_write_text, canonical_json
from imuchar_helpers.metrics import read_metrics
from imuchar_helpers.pipeline.digests import Digests, helper_listing
from imuchar_helpers.pipeline.kernels import kernel_owner
from imuchar_helpers.pipeline.messages import describe_failure, log_traceback, say
from imuchar_helpers.pipeline.paths import build_dir, display_path, done_stamp, log_path
from imuchar_helpers.pipeline.records import read_status, withdraw, write_status
from imuchar_helpers.pipeline.report import PROVENANCE_PACKAGES, git_commit, merge_metrics, write_index

# ---------------------------------------------------------------------------------------------------------------
# What the plan may trust


def metrics_problem(path: Path, run_id: str) -> str | None:
    """Why a run's ``metrics.json`` cannot be shown (unreadable, against the contract, another run's), or None."""
    try:
        metrics = read_metrics(path)
    except ImucharError as exc:
        return str(exc)
    if metrics.run_id != run_id:
        return (f"{path}: names run {metrics.run_id!r}, not {run_id!r} (copied from another run?); "
                "run make report again to merge it from this run's chapters")
    return None


def untrusted_stamps(out_root: Path, run, chapters) -> list[Path]:
    """Remove the done stamps of ``run`` that its report folder no longer backs; returns the ones removed."""
    run_dir = Path(out_root) / run.id
    removed = []
    for chapter in chapters:
        stamp = done_stamp(out_root, run.id, chapter)
        if stamp.is_file() and (read_status(run_dir, chapter)["status"] != "ok"
                                or not (run_dir / f"{chapter}.html").is_file()):
            stamp.unlink(missing_ok=True)
            removed.append(stamp)
    merged = done_stamp(out_root, run.id, "metrics")
    if merged.is_file() and (removed or _read(merged) != file_signature(run_dir / "metrics.json")):
        merged.unlink(missing_ok=True)  # metrics.json deleted, edited or replaced since the merge wrote it
        removed.append(merged)
    return removed


def file_signature(path: Path) -> str:
    """What the merge stamp holds: the size, inode and mtime of the ``metrics.json`` it wrote ("missing" when none)."""
    try:
        st = os.stat(path)
    except OSError:
        return "missing\n"
    return f"{st.st_size} {st.st_ino} {st.st_mtime_ns}\n"


def _read(path: Path) -> str | None:
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError):
        return None


def index_signature(out_root: Path, runs, extra: str) -> str:
    """A digest of everything the front page is made of: every file under OUT but the build's own (sizes, inodes,
    mtimes), the manifest's runs and ``extra`` (the helpers' digest, the commit, the packages).

    The same signature as at the last write, with ``index.html`` unchanged since, means the page would come
    out the same bytes: the build neither computes nor rewrites it (a no-op ``make report`` stays fast).
    """
    out_root = Path(out_root)
    lines = [extra, canonical_json([run.__dict__ for run in runs])]
    for base, dirs, files in os.walk(out_root):
        rel_base = Path(base).relative_to(out_root)
        if rel_base == Path("."):
            dirs[:] = [d for d in dirs if d not in (".build", ".cache")]
            files = [f for f in files if f not in ("index.html", "companion.html", "report.pdf")]
        dirs[:] = [d for d in dirs if d != ".staging"]
        dirs.sort()
        for name in sorted(files):
            try:
                st = os.stat(Path(base) / name)
            except OSError:
                continue
            lines.append(f"{(rel_base / name).as_posix()} {st.st_size} {st.st_ino} {st.st_mtime_ns}")
    for run in runs:
        for path in list(run.datasheets.values()) + [run.layout]:
            lines.append(f"input {path} {file_signature(Path(path)).strip()}")
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------------------------
# Leftovers


def clean_leftovers(out_root: Path, runs) -> list[Path]:
    """Remove the staging folders in ``OUT/<run>/.staging`` (the caller holds OUT's lock, so no chapter of OUT
    runs) and the kernel folders in TMPDIR whose chapter process is gone; returns what was removed.
    """
    removed = []
    for run in runs:
        staging = Path(out_root) / run.id / ".staging"
        if staging.is_dir():
            shutil.rmtree(staging, ignore_errors=True)
            removed.append(staging)
    lots = Path(out_root) / "lots"
    if lots.is_dir():
        for staging in lots.glob("*/.staging"):
            shutil.rmtree(staging, ignore_errors=True)
            removed.append(staging)
    tmp = Path(tempfile.gettempdir())
    try:
        names = os.listdir(tmp)
    except OSError:
        names = []
    for name in names:
        owner = kernel_owner(name)
        if owner is not None and not process_alive(owner):
            shutil.rmtree(tmp / name, ignore_errors=True)
            removed.append(tmp / name)
    return removed


# ---------------------------------------------------------------------------------------------------------------
# The build's steps that decide what is current: the merge, the front page, the start-of-build tidy


def merge(runs_path: Path, out_root: Path, run_id: str) -> bool:
    """Merge one run's ``metrics.json`` from the chapters built from its current input; True when it is consistent.

    Never raises for one run's fault (an unreadable layout, a bad chapter file, a full disk): the reason is
    printed in one line and recorded for the front page (``OUT/<run>/status/metrics.json``), the merge stamp is
    not written, and the plan goes on with the other runs. A chapter built from other bytes than the input's
    current ones is left out, its done stamp removed and the run marked for one more pass of the plan.
    """
    run_dir = out_root / run_id
    stamp = done_stamp(out_root, run_id, "metrics")
    stamp.unlink(missing_ok=True)
    try:
        run = find_run(load_manifest(runs_path), run_id, source=runs_path)
        digests = Digests(build_dir(out_root) / "digests.json")
        current = digests.of(run.csv)
        merged = merge_metrics(run, run_dir, current_sha256=current)
        stale = [chapter for chapter, state in merged["chapters"].items() if state == "stale"]
        for chapter in stale:  # its page and exports are of other bytes: withdrawn until it is built again
            done_stamp(out_root, run_id, chapter).unlink(missing_ok=True)
            withdraw(run_dir, chapter)
            write_status(run_dir, chapter, "stale", f"built from another version of {display_path(run.csv)} than it "
                                                    "holds "
                         "now; withdrawn, and built again by the next pass (run make report again if it stays)")
        marker = build_dir(out_root) / "inconsistent" / run_id
        if stale:
            atomic_write_text(marker, "\n".join(stale) + "\n")
            say(f"stale  {run_id}: {', '.join(stale)} built from other bytes than {display_path(run.csv)} holds now; "
                "left out of metrics.json and built again")
            write_status(run_dir, "metrics", "stale", f"{', '.join(stale)} built from another version of the input; "
                         "rebuilt by the next pass (run make report again if it stays)")
            return False
        marker.unlink(missing_ok=True)
        write_status(run_dir, "metrics", "ok")
        atomic_write_text(stamp, file_signature(run_dir / "metrics.json"))  # the plan re-merges when the file changes
        return True
    except Exception as exc:  # one run's fault stays in that run
        log = log_traceback(log_path(out_root, run_id, "metrics"), exc)
        reason = describe_failure(exc, None if isinstance(exc, ImucharError) else log)
        try:
            old = run_dir / "metrics.json"
            if old.is_file():  # the last merge's numbers are not this build's: withdrawn, never shown as current
                (run_dir / "stale").mkdir(exist_ok=True)
                old.replace(run_dir / "stale" / "metrics.json")
                reason += f"; the last merged metrics.json is withdrawn to {display_path(run_dir / 'stale')}"
            write_status(run_dir, "metrics", "failed", reason)
        except OSError:
            pass
        say(f"FAILED {run_id}/metrics.json: {reason}")
        return False


def front_page(runs: list[Run], out_root: Path) -> Path:
    """``OUT/index.html``, written only when something it is made of changed since it was last written."""
    digests = Digests(build_dir(out_root) / "digests.json")
    helpers = helper_listing(digests)
    versions = []
    for name in PROVENANCE_PACKAGES:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{name} -")
    stamp = build_dir(out_root) / "index.sha256"
    index = Path(out_root) / "index.html"
    signature = index_signature(out_root, runs, helpers + git_commit() + sys.version + " ".join(versions))
    try:
        if stamp.read_text() == f"{signature} {file_signature(index)}":
            return index
    except OSError:
        pass
    write_index(runs, out_root)
    try:
        atomic_write_text(stamp, f"{signature} {file_signature(index)}")
    except OSError:
        pass
    return index


def tidy(runs_path: Path, out_root: Path) -> None:
    """At the start of a build (OUT locked): leftovers of killed builds, and the read-once cache's bounds."""
    try:
        runs = load_manifest(runs_path)
    except ImucharError:
        runs = []  # the plan reports the manifest's fault
    clean_leftovers(out_root, runs)
    evicted = [p for p in clean(out_root / ".cache", Limits.from_environment()) if not p.name.startswith(".")]
    if evicted:
        say(f"cache  {len(evicted)} old entr{'y' if len(evicted) == 1 else 'ies'} removed from "
            f"{display_path(out_root / '.cache')} (CACHE_MAX_GB, CACHE_MAX_DAYS)")


def inconsistent_runs(out_root: Path) -> list[str]:
    """The ids of the runs marked inconsistent in the build folder, sorted."""
    folder = build_dir(out_root) / "inconsistent"
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
