"""The whole build of ``make report``: one per OUT at a time, the plan run by make (or by Dask), then the index.

The build locks OUT (:class:`~imuchar_helpers.pipeline.lock.OutLock`), tidies what killed builds left, writes the
plan and runs its make in its own process group, once more for a run whose input changed between its chapters,
then writes the front page and prints the summary. The plan's make is stopped (SIGTERM to the group) when this
build is interrupted or when the make that started it dies, even by ``kill -9``, so no orphaned build races the
next one.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

from imuchar_helpers.io.cache_store import process_alive
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.out_folder import check_out, mark_out
from imuchar_helpers.pipeline import distributed, estimate
from imuchar_helpers.pipeline.freshness import front_page, inconsistent_runs, tidy
from imuchar_helpers.pipeline.jobs import JOBS_ENV, MakeJobs, die_with_parent, jobserver_fds, make_jobs
from imuchar_helpers.pipeline.lock import OutLock
from imuchar_helpers.pipeline.messages import say
from imuchar_helpers.pipeline.paths import build_dir, display_path
from imuchar_helpers.pipeline.plan import plan
from imuchar_helpers.pipeline.summary import summary


def report(runs_path: Path, out_root: Path) -> int:
    """The whole build of ``make report``: lock OUT, plan, run the plan's make, regenerate the index, summarise.

    The plan's make runs in its own process group; it is stopped (SIGTERM to the group)
    when this build is interrupted or when the make that started it dies, even by
    ``kill -9``, so no orphaned build races the next one.
    """
    out_root = check_out(out_root)
    dask = distributed.settings()  # DASK, SCHEDULER and DASK_WORKERS checked before anything starts
    mark_out(out_root)
    parent = int(os.environ.get("IMUCHAR_PARENT_PID", "0") or 0)
    fds = jobserver_fds()
    # Keep make's flags (-j, the jobserver) but none of the caller's variable definitions, which make would expand.
    jobs = make_jobs(os.environ.get("MAKEFLAGS", ""), os.environ.get(JOBS_ENV), jobserver_open=bool(fds))
    fds = fds if jobs.jobserver else ()
    with OutLock(out_root):
        tidy(runs_path, out_root)
        for line in estimate.estimate(runs_path, out_root):  # before it starts: how long each run should take
            say(line)
        if dask.wanted:  # SCHEDULER=tcp://host:8786 or DASK=local: the chapters as Dask tasks
            return distributed.build_with_dask(runs_path, out_root, dask.scheduler, local=dask.local,
                                               workers=dask.workers, parent=parent)
        say(f"jobs   {jobs.jobs or 'any number of'} chapter(s) at a time ({jobs.why})")
        for attempt in (1, 2):  # a second pass only for a run whose input changed between its chapters
            shutil.rmtree(build_dir(out_root) / "inconsistent", ignore_errors=True)
            status = _run_plan(plan(runs_path, out_root), jobs, fds, parent)
            if status == 130 or not inconsistent_runs(out_root):
                break
            say("again  a run's input changed while it was built; its chapters are built again from one version")
        if status == 130:
            say("report: stopped before it finished; run make report again")
            return 130
        runs = load_manifest(runs_path)
        say(f"index  {display_path(front_page(runs, out_root))}")
        result = summary(runs_path, out_root)
        if status != 0:
            say(f"report: the plan's make exited {status}; run make report again (the log of each chapter is in "
                f"{display_path(build_dir(out_root) / 'logs')})")
            return status
        return result


def _run_plan(planned: Path, jobs: MakeJobs, fds: tuple[int, ...], parent: int) -> int:
    """Run the plan's make (``-k``: one run's failed target never stops the others); its exit status, 130 when
    stopped.
    """
    command = [os.environ.get("IMUCHAR_MAKE") or "make", "-s", "-k", "--no-print-directory", *jobs.arguments,
               "-C", str(planned.parent), "-f", planned.name, "all"]
    env = dict(os.environ)
    env["MAKEFLAGS"] = jobs.makeflags
    env.pop("MAKEOVERRIDES", None)
    env.pop("MFLAGS", None)
    child = subprocess.Popen(command, pass_fds=fds, env=env, start_new_session=True, preexec_fn=die_with_parent)
    stop = threading.Event()
    stopped_at: list[float] = []

    def halt(*_):
        stopped_at.append(time.monotonic())
        stop.set()
        try:
            os.killpg(child.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass

    def watch():
        start_ppid = os.getppid()
        while not stop.wait(0.3):
            if os.getppid() != start_ppid or (parent and not process_alive(parent)):
                say("stopping: the make that started this build is gone")
                halt()
                return

    previous = {sig: signal.signal(sig, halt) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        while True:
            try:
                status = child.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if stopped_at and time.monotonic() - stopped_at[0] > 10:
                    try:
                        os.killpg(child.pid, signal.SIGKILL)  # it did not stop when asked
                    except ProcessLookupError:
                        pass
    finally:
        stopped = stop.is_set()
        stop.set()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 130 if stopped else status
