"""Benchmark: a chapter's fixed import cost, with and without jsonschema's IRI grammar.

Every chapter pays two imports that validate JSON: its build process imports papermill (nbformat, then jsonschema),
and its kernel validates its metrics against the schema (jsonschema). jsonschema loads ``rfc3987_syntax`` when it is
installed, which compiles a Lark grammar on import; :func:`imuchar_helpers.json_contract.skip_iri_grammar` marks it
absent first. In one run, each in fresh interpreters (best of ``--repeats``), this times

* ``import papermill``, as the build process does;
* ``import jsonschema``, as the kernel's metrics check does;

plain and after ``skip_iri_grammar()``, and prints the seconds and the ratio plain/skipped.

Usage::

    python bench/bench_imports.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

SKIP = "from imuchar_helpers.json_contract import skip_iri_grammar; skip_iri_grammar(); "
CASES = {
    "import papermill (a chapter's build process)": "import papermill",
    "import jsonschema (the metrics check, in its kernel)": "import jsonschema",
}


def _best_time(code: str, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        best = min(best, time.perf_counter() - start)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    baseline = _best_time("import imuchar_helpers.json_contract", args.repeats)
    print(f"interpreter start and imuchar_helpers.json_contract: {baseline:.2f} s (in every time below)")
    print(f"{'what':54s} {'plain s':>8s} {'skipped s':>10s} {'ratio':>6s}")
    for name, code in CASES.items():
        plain = _best_time(code, args.repeats)
        skipped = _best_time(SKIP + code, args.repeats)
        print(f"{name:54s} {plain:8.2f} {skipped:10.2f} {plain / skipped:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
