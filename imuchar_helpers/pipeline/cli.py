"""The report build, driven by the Makefile.

``python -m imuchar_helpers.pipeline report``   the whole build: lock OUT, plan, run the plan's make, index, summary
``python -m imuchar_helpers.pipeline plan``     writes OUT/.build/plan.mk and the input-digest stamps of every chapter
``python -m imuchar_helpers.pipeline chapter``  executes one chapter of one run (papermill) and renders it (nbconvert)
``python -m imuchar_helpers.pipeline merge``    merges one run's metrics.json
``python -m imuchar_helpers.pipeline fleet``    executes one lot's fleet chapter (06_fleet) after its runs' merges
``python -m imuchar_helpers.pipeline index``    writes OUT/index.html
``python -m imuchar_helpers.pipeline summary``  prints what was built and failed; exits 1 if anything failed
``python -m imuchar_helpers.pipeline pdf``      prints the front page and every built chapter to OUT/report.pdf

Each command is one module's: :mod:`~imuchar_helpers.pipeline.build` (report), :mod:`~imuchar_helpers.pipeline.plan`,
:mod:`~imuchar_helpers.pipeline.execute` (chapter), :mod:`~imuchar_helpers.pipeline.freshness` (merge, index),
:mod:`~imuchar_helpers.pipeline.fleet`, :mod:`~imuchar_helpers.pipeline.summary` and
:mod:`~imuchar_helpers.pipeline.report` (pdf). A command never prints a traceback: one line, the traceback in a log.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.manifest import load_manifest
from imuchar_helpers.io.out_folder import check_out
from imuchar_helpers.pipeline.build import report
from imuchar_helpers.pipeline.execute import run_chapter
from imuchar_helpers.pipeline.fleet import run_fleet
from imuchar_helpers.pipeline.freshness import front_page, merge
from imuchar_helpers.pipeline.messages import describe_failure, log_traceback, say
from imuchar_helpers.pipeline.paths import build_dir, display_path
from imuchar_helpers.pipeline.plan import plan
from imuchar_helpers.pipeline.report import print_pdf, write_companion
from imuchar_helpers.pipeline.summary import summary


def _paths(args) -> tuple[Path, Path]:
    """The manifest and OUT: from ``--context`` (the plan's recipes) or from ``--runs``/``--out``."""
    if args.context:
        context = json.loads(Path(args.context).read_text())
        os.chdir(context["root"])
        return Path(context["runs"]), Path(context["out"])
    runs = os.environ.get("IMUCHAR_RUNS") if args.runs is None else args.runs
    out = os.environ.get("IMUCHAR_OUT") if args.out is None else args.out
    runs = Path(runs) if runs else Path("data/runs.toml")
    if not str(runs).strip():
        raise ImucharError("RUNS is empty; give the run manifest, e.g. make report RUNS=data/runs.toml")
    return runs, check_out("reports" if out is None else out)


def _stop_on_sigterm() -> None:
    """SIGTERM and SIGHUP (the build stopping its plan's make) unwind like Ctrl-C, so a chapter removes its
    staging folder and kills its kernel instead of dying on the spot.
    """
    def stop(signum, _frame):
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)


def main(argv: list[str] | None = None) -> int:
    """``python -m imuchar_helpers.pipeline COMMAND``: run one step of the report build; the exit status."""
    parser = argparse.ArgumentParser(prog="python -m imuchar_helpers.pipeline", description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("report", "plan", "chapter", "merge", "fleet", "index", "summary", "pdf"))
    parser.add_argument("--runs", help="the run manifest (default: $IMUCHAR_RUNS, else data/runs.toml)")
    parser.add_argument("--out", help="the report folder (default: $IMUCHAR_OUT, else reports)")
    parser.add_argument("--context", help="OUT/.build/context.json, written by plan (the plan's recipes)")
    parser.add_argument("--run", help="a run id (chapter, merge)")
    parser.add_argument("--chapter", help="a chapter notebook name (chapter)")
    parser.add_argument("--lot", help="a lot's report folder name, lots/<lot> (fleet)")
    args = parser.parse_args(argv)
    if args.command in ("chapter", "fleet", "merge"):
        _stop_on_sigterm()
    try:
        runs_path, out_root = _paths(args)
        if args.command == "report":
            return report(runs_path, out_root)
        if args.command == "plan":
            say(f"plan   {display_path(plan(runs_path, out_root))}")
        elif args.command == "chapter":
            run_chapter(runs_path, out_root, args.run, args.chapter)
        elif args.command == "merge":
            merge(runs_path, out_root, args.run)
        elif args.command == "fleet":
            run_fleet(runs_path, out_root, args.lot)
        elif args.command == "pdf":
            companion = write_companion(load_manifest(runs_path), out_root)
            say(f"pdf    {display_path(print_pdf(companion, out_root / 'report.pdf'))}")
        elif args.command == "index":
            say(f"index  {display_path(front_page(load_manifest(runs_path), out_root))}")
        else:
            return summary(runs_path, out_root)
    except ImucharError as exc:
        say(f"error: {exc}")
        return 2
    except Exception as exc:  # never a traceback on the terminal: one line, the traceback in a log
        folder = build_dir(out_root) if "out_root" in locals() else Path(".")
        log = log_traceback(folder / "logs" / f"{args.command}{'-' + args.run if args.run else ''}.log", exc)
        say(f"error: {args.command}{' ' + args.run if args.run else ''}: {describe_failure(exc, log)}")
        return 2
    return 0
