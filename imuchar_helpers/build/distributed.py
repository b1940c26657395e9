"""The report build on a Dask distributed cluster: every chapter of every run is one task.

``make report SCHEDULER=tcp://host:8786`` (a running cluster) or ``make report DASK=local``
(a cluster of ``DASK_WORKERS`` local processes, default 2): :func:`imuchar_helpers.build.build.report`
takes the OUT lock and calls :func:`build_with_dask` instead of running the plan's make. By hand::

    python -m imuchar_helpers.build.distributed --runs RUNS --out OUT [--scheduler ADDRESS | --local]

Each task calls :func:`imuchar_helpers.build.build.run_chapter`, the same
function a single-machine ``make report`` runs for one chapter, with its
failure handling (a failed chapter is recorded for the index and reported
in one line, never raised) and its atomic writes, so the outputs are the
same bytes. A chapter that reads another's outputs (``CHAPTER_NEEDS``: the
gyro model needs the Allan chapter) is submitted with that chapter's task as
a dependency. When every chapter of a run has finished, the run's
``metrics.json`` is merged here, then the index is written.

Workers need the same project checkout and environment, and the same paths
to the data and to OUT (shared storage: NFS, SMB or a cluster file system
mounted at the same place everywhere); see the README's "Many runs on many
machines".
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from imuchar_helpers.build.build import CHAPTER_NEEDS, merge, plan, run_chapter, summary
from imuchar_helpers.build.report import write_index
from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import load_manifest

SCHEDULER_ENV = "SCHEDULER"
LOCAL_WORKERS_ENV = "DASK_WORKERS"


def _chapter_task(runs_path: str, out_root: str, run_id: str, chapter: str, *needs) -> tuple[str, str, bool, float]:
    """One chapter on a worker; ``needs`` are the results of the chapters it waits for (ordering only)."""
    del needs
    started = time.perf_counter()
    ok = run_chapter(Path(runs_path), Path(out_root), run_id, chapter)
    return run_id, chapter, ok, time.perf_counter() - started


def build_on_cluster(runs_path: Path, out_root: Path, client) -> int:
    """Build every chapter of ``runs_path`` into ``out_root`` through ``client``; returns summary's exit code."""
    from dask.distributed import as_completed

    runs_path, out_root = Path(runs_path).resolve(), Path(out_root).resolve()
    runs = load_manifest(runs_path)
    out_root.mkdir(parents=True, exist_ok=True)
    plan(runs_path, out_root)  # the input stamps and each run's entry, as before a make build
    futures, by_run = [], {}
    for run in runs:
        submitted = {}
        for chapter in run.chapters:
            needs = [submitted[dep] for dep in CHAPTER_NEEDS.get(chapter, ()) if dep in submitted]
            future = client.submit(_chapter_task, str(runs_path), str(out_root), run.id, chapter, *needs,
                                   key=f"imuchar-{run.id}-{chapter}-{time.time_ns()}", pure=False, retries=0)
            submitted[chapter] = future
            futures.append(future)
        by_run[run.id] = (run, len(submitted))
    left = {run_id: count for run_id, (_, count) in by_run.items()}
    done = 0
    for future in as_completed(futures):
        try:
            run_id, chapter, ok, seconds = future.result()
        except Exception as exc:  # a worker lost mid-chapter: the chapter stays unbuilt and summary says so
            _say(f"FAILED {future.key}: the worker died ({type(exc).__name__}: {exc})")
            continue
        done += 1
        _say(f"[{done}/{len(futures)}] {run_id}/{chapter} {'ok' if ok else 'failed'} in {seconds:.0f} s")
        left[run_id] -= 1
        if left[run_id] == 0:
            merge(runs_path, out_root, run_id)
    _say(f"index  {write_index(runs, out_root)}")
    return summary(runs_path, out_root)


def _say(message: str) -> None:
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


def wanted() -> bool:
    """Whether the environment asks for a Dask build (``SCHEDULER`` or ``DASK`` set)."""
    return bool(os.environ.get(SCHEDULER_ENV) or os.environ.get("DASK"))


def local_workers() -> int:
    """``$DASK_WORKERS`` (default 2) as a count of local worker processes; one line when it is not a whole number ≥ 1.

    Zero workers would leave every task waiting for ever, so it is refused before a cluster starts.
    """
    text = os.environ.get(LOCAL_WORKERS_ENV, "2").strip() or "2"
    try:
        workers = int(text)
    except ValueError:
        workers = 0
    if workers < 1 or workers > 256:
        raise ImucharError(f"{LOCAL_WORKERS_ENV}={text[:20]!r} is not a number of local workers (a whole number from 1 to 256); "
                           f"set e.g. {LOCAL_WORKERS_ENV}=2")
    return workers


def build_with_dask(runs_path: Path, out_root: Path, scheduler: str | None = None, *, local: bool = False) -> int:
    """The whole build on the cluster at ``scheduler`` (default ``$SCHEDULER``), or on a local one (``local``)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        _say("error: the Dask build needs dask and distributed (pinned in requirements.lock): make setup")
        return 2
    scheduler = None if local else (scheduler or os.environ.get(SCHEDULER_ENV) or None)
    try:
        if scheduler:
            with Client(scheduler, timeout="30s") as client:
                return build_on_cluster(runs_path, out_root, client)
        workers = local_workers()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            return build_on_cluster(runs_path, out_root, client)
    except ImucharError as exc:
        _say(f"error: {exc}")
        return 2
    except OSError as exc:
        _say(f"error: cannot reach the Dask scheduler {scheduler} ({exc}); start it with `dask scheduler` or use DASK=local")
        return 2


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.build.distributed", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("data/runs.toml"))
    parser.add_argument("--out", type=Path, default=Path("reports"))
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=os.environ.get(SCHEDULER_ENV) or None, help="tcp://host:8786 of a running cluster")
    where.add_argument("--local", action="store_true", help="start a local cluster (DASK_WORKERS processes, default 2)")
    args = parser.parse_args(argv)
    return build_with_dask(args.runs, args.out, args.scheduler, local=args.local)


if __name__ == "__main__":
    raise SystemExit(main())
