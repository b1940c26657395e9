"""How the plan's make runs: how many chapters at once (JOBS, make -jN, a parent make's jobserver), and tied to the
life of the build that started it. One build per OUT at a time is :mod:`imuchar_helpers.pipeline.lock`'s.
"""

from __future__ import annotations

import os
import re
import signal
from dataclasses import dataclass

from imuchar_helpers.errors import ImucharError

#: The chapters the plan's make runs at once, from the Makefile's JOBS (see :func:`make_jobs`).
JOBS_ENV = "IMUCHAR_JOBS"


def jobserver_fds() -> tuple[int, ...]:
    """The jobserver pipe a parent make handed down (``+`` recipe), so the plan's make shares its -j slots."""
    match = re.search(r"--jobserver-(?:auth|fds)=(\d+),(\d+)", os.environ.get("MAKEFLAGS", ""))
    if not match:
        return ()
    fds = tuple(int(g) for g in match.groups())
    try:
        for fd in fds:
            os.fstat(fd)
    except OSError:
        return ()
    return fds


#: The caller's -j (``-j4``, or a bare ``-j``: no limit) and jobserver in MAKEFLAGS.
_J_FLAG = re.compile(r"(?:^|\s)-j(\d*)(?=\s|$)")
_JOBSERVER_FLAG = re.compile(r"\s*--jobserver-(?:auth|fds)=\S+")


def default_jobs() -> int:
    """The cores this process may run on (its CPU affinity where the system says, else ``os.cpu_count()``)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return max(os.cpu_count() or 1, 1)


def check_jobs(value: str) -> int:
    """``JOBS`` as a positive whole number, else one line saying what to give."""
    text = str(value).strip()
    if not text.isascii() or not text.isdigit() or int(text) < 1:
        raise ImucharError(f"JOBS={value!r} is not a positive whole number of chapters to run at once; "
                           "give e.g. JOBS=2, JOBS=1 for a serial build, or leave JOBS out to use the machine's "
                           f"{default_jobs()} cores")
    return int(text)


@dataclass(frozen=True)
class MakeJobs:
    """How the plan's make runs its chapters in parallel.

    Attributes
    ----------
    makeflags : str
        MAKEFLAGS for the plan's make (the caller's flags, without a jobserver it does not share).
    arguments : tuple of str
        Extra arguments (``("-j2",)``), or () when the caller's -j or jobserver decides.
    jobserver : bool
        Whether the plan's make shares the caller's jobserver (its -j slots).
    jobs : int or None
        Chapters at a time; None for a bare ``-j`` (no limit).
    why : str
        Where the number came from, for the build's log line.
    """

    makeflags: str
    arguments: tuple[str, ...]
    jobserver: bool
    jobs: int | None
    why: str


def make_jobs(makeflags: str, jobs: str | None, *, cpus: int | None = None, jobserver_open: bool = True) -> MakeJobs:
    """The plan's make's parallelism from the caller's MAKEFLAGS and ``JOBS`` (``$IMUCHAR_JOBS``).

    In order: ``JOBS=N`` when given (``JOBS=1``: serial); else the caller's ``-jN``
    (``make -j1 report`` is serial, ``make -j2 report`` shares its jobserver, passed down as
    descriptors, ``jobserver_open``, or as GNU make 4.4's named pipe); else as many
    chapters at a time as the machine has cores (``cpus``, default :func:`default_jobs`).

    Raises
    ------
    ImucharError
        ``JOBS`` is not a positive whole number.
    """
    flags = makeflags.split(" -- ", 1)[0]
    if jobs is not None and str(jobs).strip():
        n = check_jobs(jobs)
        flags = _JOBSERVER_FLAG.sub("", _J_FLAG.sub(" ", flags)).strip()
        return MakeJobs(flags, (f"-j{n}",), False, n, f"JOBS={n}")
    given = _J_FLAG.search(flags)
    shared = bool(_JOBSERVER_FLAG.search(flags))
    if given:
        n = int(given.group(1)) if given.group(1) else None
        fifo = "--jobserver-auth=fifo:" in flags  # GNU make 4.4's named jobserver: open by path, no descriptors needed
        if shared and not jobserver_open and not fifo:  # a recipe without "+": the slots are not ours, keep the number
            flags = _JOBSERVER_FLAG.sub("", _J_FLAG.sub(" ", flags)).strip()
            return MakeJobs(flags, (f"-j{n}",) if n else ("-j",), False, n, f"make -j{n or ''}")
        return MakeJobs(flags.strip(), (), shared, n, f"make -j{n or ''}")
    n = cpus or default_jobs()
    return MakeJobs(_JOBSERVER_FLAG.sub("", flags).strip(), (f"-j{n}",), False, n, f"the machine's {n} cores; JOBS=1 "
                                                                                   "or make -j1 for a serial build")


def die_with_parent() -> None:
    """In the plan's make (between fork and exec): receive SIGTERM when this build's process dies, however it dies."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        pass


