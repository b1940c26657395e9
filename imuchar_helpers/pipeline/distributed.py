"""The report build on a Dask distributed cluster: every chapter of every run is one task.

``make report SCHEDULER=tcp://host:8786`` (a running cluster) or ``make report DASK=local``
(a cluster of ``DASK_WORKERS`` local processes, default 2): :func:`imuchar_helpers.pipeline.build.report`
takes the OUT lock and calls :func:`build_with_dask` instead of running the plan's make. The make
variables reach the build verbatim through ``IMUCHAR_DASK``, ``IMUCHAR_SCHEDULER`` and
``IMUCHAR_DASK_WORKERS`` (:func:`settings` checks them: ``DASK`` is ``local``, or ``0``/``off``/empty for
the plain build; anything else is refused with one line). By hand::

    python -m imuchar_helpers.pipeline.distributed --runs RUNS --out OUT [--scheduler ADDRESS | --local]

Each task calls :func:`imuchar_helpers.pipeline.execute.run_chapter`, the same
function a single-machine ``make report`` runs for one chapter, with its
failure handling (a failed chapter is recorded for the index and reported
in one line, never raised) and its atomic writes, so the outputs are the
same bytes. A chapter is submitted only when it is out of date (its done
stamp does not hold its current input digest, or a chapter it needs is
rebuilt), as the plan's make decides on one machine. A chapter that reads
another's outputs (``CHAPTER_NEEDS``: the gyro model needs the Allan
chapter) is submitted with that chapter's task as a dependency. When every
chapter of a run has finished, the run's ``metrics.json`` is merged here,
then each lot's fleet chapter runs, then the index is written.

When the make that started the build dies (even by ``kill -9``) or the
build gets SIGTERM or Ctrl-C, the build cancels its tasks, stops the local
cluster and every process under it (workers, their kernels) and exits
without writing the index. On a remote cluster a chapter already running
on a worker finishes there; nothing more is submitted.

Workers need the same project checkout and environment, and the same paths
to the data and to OUT (shared storage: NFS, SMB or a cluster file system
mounted at the same place everywhere); see docs/scaling.md, "Many runs on many
machines".
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.cache_store import process_alive
from imuchar_helpers.io.manifest import LOTS_FOLDER, load_manifest, lot_slug, lots
from imuchar_helpers.pipeline.execute import CHAPTER_NEEDS, run_chapter
from imuchar_helpers.pipeline.fleet import FLEET_CHAPTER, run_fleet
from imuchar_helpers.pipeline.freshness import front_page, merge
from imuchar_helpers.pipeline.messages import say
from imuchar_helpers.pipeline.paths import display_path, done_stamp, inputs_stamp
from imuchar_helpers.pipeline.plan import plan
from imuchar_helpers.pipeline.summary import summary

SCHEDULER_ENV = "IMUCHAR_SCHEDULER"
DASK_ENV = "IMUCHAR_DASK"
LOCAL_WORKERS_ENV = "IMUCHAR_DASK_WORKERS"
#: The values DASK may take: a local cluster, or the plain make build.
DASK_LOCAL = ("local",)
DASK_OFF = ("", "0", "off", "no")
#: How long a local cluster may take to start, and a remote scheduler to answer, s.
START_TIMEOUT_S = 60
_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss|inproc)://[^\s'\"`$;|&<>]+$")


@dataclass(frozen=True)
class DaskSettings:
    """What the make command line asked of Dask: ``wanted`` (a Dask build at all), ``local`` (DASK=local),
    ``scheduler`` (SCHEDULER=, a running cluster's address) and ``workers`` (DASK_WORKERS=, local processes).
    """

    wanted: bool
    local: bool
    scheduler: str | None
    workers: int


def _env(name: str, fallback: str) -> str:
    """``IMUCHAR_<NAME>`` (what the Makefile passes, verbatim), else the plain variable (a build run by hand)."""
    value = os.environ.get(name)
    return value if value else os.environ.get(fallback, "")


def settings() -> DaskSettings:
    """DASK, SCHEDULER and DASK_WORKERS, checked; one line (ImucharError) for a value that is not documented."""
    dask = _env(DASK_ENV, "DASK").strip()
    scheduler = _env(SCHEDULER_ENV, "SCHEDULER").strip()
    workers_text = _env(LOCAL_WORKERS_ENV, "DASK_WORKERS").strip()
    if dask.lower() not in DASK_LOCAL + DASK_OFF:
        raise ImucharError(f"DASK={dask!r} is not a value DASK takes: give DASK=local for a local Dask cluster, "
                           "SCHEDULER=tcp://host:8786 for a running one, or DASK=0 (or leave it out) for the plain "
                           "build")
    local = dask.lower() in DASK_LOCAL
    if scheduler and not _ADDRESS.match(scheduler):
        raise ImucharError(f"SCHEDULER={scheduler!r} is not a Dask scheduler address; give e.g. "
                           "SCHEDULER=tcp://head:8786")
    if scheduler and local:
        raise ImucharError(f"DASK=local and SCHEDULER={scheduler} ask for two clusters; give one of them")
    if scheduler and dask and not local:
        raise ImucharError(f"DASK={dask} (the plain build) and SCHEDULER={scheduler} (a Dask cluster) disagree; give "
                           "one of them")
    workers = 2
    if workers_text:
        if not (workers_text.isascii() and workers_text.isdigit()) or not 1 <= int(workers_text) <= 256:
            raise ImucharError(f"DASK_WORKERS={workers_text!r} is not a whole number of local worker processes from 1 "
                               "to 256; give e.g. DASK_WORKERS=2 (the default)")
        workers = int(workers_text)
    return DaskSettings(wanted=local or bool(scheduler), local=local, scheduler=scheduler or None, workers=workers)


def wanted() -> bool:
    """Whether the environment asks for a Dask build (DASK=local or a SCHEDULER)."""
    return settings().wanted


def _chapter_task(runs_path: str, out_root: str, run_id: str, chapter: str, *needs) -> tuple[str, str, bool, float]:
    """One chapter on a worker; ``needs`` are the results of the chapters it waits for (ordering only)."""
    del needs
    started = time.perf_counter()
    ok = run_chapter(Path(runs_path), Path(out_root), run_id, chapter)
    return run_id, chapter, ok, time.perf_counter() - started


def _fleet_task(runs_path: str, out_root: str, slug: str) -> tuple[str, str, bool, float]:
    started = time.perf_counter()
    ok = run_fleet(Path(runs_path), Path(out_root), slug)
    return f"{LOTS_FOLDER}/{slug}", FLEET_CHAPTER, ok, time.perf_counter() - started


def up_to_date(out_root: Path, key: str, chapter: str) -> bool:
    """Whether a chapter's done stamp holds its current input digest (what the plan's make decides by time)."""
    try:
        return done_stamp(out_root, key, chapter).read_text() == inputs_stamp(out_root, key, chapter).read_text()
    except OSError:
        return False


class Stop(Exception):
    """The build was asked to stop (the make that started it died, SIGTERM, Ctrl-C)."""


def build_on_cluster(runs_path: Path, out_root: Path, client, stop: threading.Event | None = None) -> int:
    """Build every out-of-date chapter of ``runs_path`` into ``out_root`` through ``client``; returns summary's exit
    code.

    Raises
    ------
    Stop
        When ``stop`` is set: the tasks are cancelled and nothing more (no merge, no index) is written.
    """
    stop = stop or threading.Event()
    runs_path, out_root = Path(runs_path).resolve(), Path(out_root).resolve()
    runs = load_manifest(runs_path)
    out_root.mkdir(parents=True, exist_ok=True)
    # the input stamps, as before a make build (and stamps the outputs no longer back removed)
    plan(runs_path, out_root)
    futures, left, merge_due, owner = _submit_chapters(client, runs, runs_path, out_root)
    say(f"dask   {len(futures)} chapter(s) out of date" + ("" if futures else "; nothing to build"))

    def merged(run_id: str) -> None:
        if merge_due[run_id]:
            merge(runs_path, out_root, run_id)

    for run_id, count in left.items():
        if count == 0:
            merged(run_id)
    _wait_for_chapters(client, futures, left, owner, merged, stop)
    _build_lots(client, runs, runs_path, out_root, merge_due, stop)
    if stop.is_set():
        raise Stop()
    say(f"index  {display_path(front_page(runs, out_root))}")
    return summary(runs_path, out_root)


def _submit_chapters(client, runs, runs_path: Path, out_root: Path) -> tuple[list, dict, dict, dict]:
    """Submit every out-of-date chapter (after the chapters it needs); (futures, chapters left per run, whether
    each run's merge is due, the run of each future's key).
    """
    futures, left, merge_due, owner = [], {}, {}, {}
    for run in runs:
        submitted, rebuilt = {}, set()
        for chapter in run.chapters:
            needs = [dep for dep in CHAPTER_NEEDS.get(chapter, ()) if dep in run.chapters]
            if up_to_date(out_root, run.id, chapter) and not rebuilt.intersection(needs):
                continue
            rebuilt.add(chapter)
            after = [submitted[dep] for dep in needs if dep in submitted]
            future = client.submit(_chapter_task, str(runs_path), str(out_root), run.id, chapter, *after,
                                   key=f"imuchar-{run.id}-{chapter}-{time.time_ns()}", pure=False, retries=0)
            submitted[chapter] = future
            futures.append(future)
            owner[future.key] = run.id
        left[run.id] = len(submitted)
        merge_due[run.id] = bool(submitted) or not done_stamp(out_root, run.id, "metrics").is_file()
    return futures, left, merge_due, owner


def _wait_for_chapters(client, futures: list, left: dict, owner: dict, merged, stop: threading.Event) -> None:
    """Report each chapter as it finishes and merge a run when its last chapter has; Stop when ``stop`` is set."""
    from dask.distributed import wait

    total, done = len(futures), 0
    waiting = set(futures)
    while waiting:
        if stop.is_set():
            client.cancel(list(waiting))
            stop_descendants()  # now, while the local workers' kernels are still under this process
            raise Stop()
        try:
            finished, _ = wait(list(waiting), timeout=0.5, return_when="FIRST_COMPLETED")
        except TimeoutError:
            continue
        for future in finished:
            waiting.discard(future)
            run_id = owner[future.key]
            try:
                _, chapter, ok, seconds = future.result()
                done += 1
                say(f"[{done}/{total}] {run_id}/{chapter} {'ok' if ok else 'failed'} in {seconds:.0f} s")
            except Exception as exc:  # a worker lost mid-chapter: the chapter stays unbuilt and summary says so
                say(f"FAILED {future.key}: the worker died ({type(exc).__name__}: {exc})")
            left[run_id] -= 1
            if left[run_id] == 0:
                merged(run_id)


def _build_lots(client, runs, runs_path: Path, out_root: Path, merge_due: dict, stop: threading.Event) -> None:
    """Each lot's fleet chapter after its units' merges, as the plan orders it (when it is out of date)."""
    for name, members in lots(runs).items():
        slug = lot_slug(name)
        if stop.is_set():
            raise Stop()
        if up_to_date(out_root, f"{LOTS_FOLDER}/{slug}", FLEET_CHAPTER) and not any(merge_due[r.id] for r in members):
            continue
        key, chapter, ok, seconds = client.submit(_fleet_task, str(runs_path), str(out_root), slug,
                                                  key=f"imuchar-lot-{slug}-{time.time_ns()}", pure=False).result()
        say(f"lot    {key} {'ok' if ok else 'failed'} in {seconds:.0f} s")


def _descendants(pid: int) -> list[int]:
    """Every process under ``pid`` (from /proc), children before grandchildren."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                ppid = int(handle.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    found, queue = [], list(children.get(pid, []))
    while queue:
        child = queue.pop(0)
        found.append(child)
        queue.extend(children.get(child, []))
    return found


def stop_descendants() -> None:
    """Kill every process under this one (the local cluster's nannies and workers, their kernels) at once.

    SIGKILL in one sweep, so no nanny restarts a worker it sees die; multiprocessing's resource tracker is
    left to end with this process (killing it only makes it relaunch, noisily). Kernel folders the workers
    leave are removed by the next build (they are named after their dead worker's pid).
    """
    logging.getLogger("distributed").setLevel(logging.CRITICAL)  # the cluster's shutdown chatter is not news
    for pid in _descendants(os.getpid()):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as handle:
                if b"resource_tracker" in handle.read():
                    continue
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def _watch(stop: threading.Event, parent: int) -> None:
    """Set ``stop`` when the make that started this build is gone (or this process was re-parented)."""
    start_ppid = os.getppid()
    while not stop.wait(0.3):
        if os.getppid() != start_ppid or (parent and not process_alive(parent)):
            say("stopping: the make that started this build is gone")
            stop.set()


def build_with_dask(runs_path: Path, out_root: Path, scheduler: str | None = None, *, local: bool = False,
                    workers: int | None = None, parent: int = 0) -> int:
    """The whole build on the cluster at ``scheduler``, or on a local one (``local``, ``workers`` processes).

    Stops (exit 130, nothing more written) when the make ``parent`` dies or on SIGTERM, SIGHUP or Ctrl-C.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        say("error: the Dask build needs dask and distributed (pinned in requirements.lock): make setup")
        return 2
    scheduler = None if local else scheduler
    workers = workers or 2
    stop = threading.Event()
    watcher = threading.Thread(target=_watch, args=(stop, parent), daemon=True)
    watcher.start()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM,
                                                                               signal.SIGHUP)}
    try:
        if scheduler:
            say(f"dask   the cluster at {scheduler}")
            with Client(scheduler, timeout=f"{START_TIMEOUT_S}s") as client:
                return build_on_cluster(runs_path, out_root, client, stop)
        say(f"dask   a local cluster of {workers} worker process(es) (DASK_WORKERS)")
        with (LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           timeout=f"{START_TIMEOUT_S}s") as cluster,
              Client(cluster, timeout=f"{START_TIMEOUT_S}s") as client):
            try:
                return build_on_cluster(runs_path, out_root, client, stop)
            except Stop:
                # The workers are killed already; closing the cluster would wait on them for its timeouts.
                stop_descendants()
                say("report: stopped before it finished; run make report again")
                os._exit(130)
            finally:
                logging.getLogger("distributed").setLevel(logging.ERROR)  # the cluster's shutdown chatter is not news
    except Stop:
        stop_descendants()
        say("report: stopped before it finished; run make report again")
        return 130
    except ImucharError as exc:
        say(f"error: {exc}")
        return 2
    except (OSError, TimeoutError) as exc:
        where = f"the Dask scheduler {scheduler}" if scheduler else f"a local Dask cluster of {workers} worker(s)"
        say(f"error: cannot start or reach {where} within {START_TIMEOUT_S} s ({type(exc).__name__}: {exc}); "
            "start it with `dask scheduler`, or use DASK=local" if scheduler else
            f"error: cannot start {where} within {START_TIMEOUT_S} s ({type(exc).__name__}: {exc}); "
            "try DASK_WORKERS=1, or the plain build (leave DASK out)")
        return 2
    finally:
        stop.set()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def main(argv: list[str] | None = None) -> int:
    """``python -m imuchar_helpers.pipeline.distributed``: build the chapters on a Dask cluster; the exit status."""
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.pipeline.distributed",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("data/runs.toml"))
    parser.add_argument("--out", type=Path, default=Path("reports"))
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, help="tcp://host:8786 of a running cluster")
    where.add_argument("--local", action="store_true", help="start a local cluster (DASK_WORKERS processes, default 2)")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes (with --local)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    return build_with_dask(args.runs, args.out, args.scheduler, local=args.local or not args.scheduler,
                           workers=args.workers)


if __name__ == "__main__":
    raise SystemExit(main())
