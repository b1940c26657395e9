"""Monte Carlo validation of the selected noise model (imuchar_helpers.analysis.noise_model).

Seeded synthetic records with known IEEE 952 and Gauss-Markov terms go
through the code path the Allan chapter uses, ``allan_deviation(rate, fs,
taus="dense", noise_model="auto")`` then ``fit_selected_model``, and per term
the bias, the spread and the coverage of the stated 68 % intervals are
measured, with the issue's acceptance checks. The table is printed and
written as markdown (``imuchar_helpers/data/noise_model_validation.md`` by default, which
:func:`imuchar_helpers.analysis.noise_model.methods_note` shows).

Usage::

    python bench/validate_noise_model.py [--seeds 200] [--hours 5] [--fs 100] [--out
    imuchar_helpers/data/noise_model_validation.md]

Exit status 1 when a target is missed (coverage outside 55–85 %, bias of N
≥ 5 % or of a resolved B or K ≥ 10 %, or a "done when" check fails).
"""

from __future__ import annotations

import argparse
import collections
import math
import multiprocessing
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.stats

from imuchar_helpers.analysis.allan import allan_deviation
from imuchar_helpers.analysis.noise import flicker_noise, gauss_markov_noise, random_walk_noise, white_noise
from imuchar_helpers.analysis.noise_model import fit_selected_model, precision_limit
from imuchar_helpers.analysis.periodic_lines import find_periodic_lines
from imuchar_helpers.units import DEG_S_RT_S_TO_DEG_H_RT_H

DEG_H = 1.0 / 3600.0  # deg/h in deg/s


@dataclass(frozen=True)
class Case:
    """A synthetic gyro channel: raw coefficients in deg/s units (Q deg, N deg/√s, B deg/s, K deg/s/√s)."""

    name: str
    Q: float = 0.0
    N: float = 0.0
    B: float = 0.0
    K: float = 0.0
    gm_sigma: float = 0.0
    gm_tau_c: float = 0.0
    chain: str = ""  # the sensor's output chain: "" (independent samples), "bartlett8" or "butter4"
    lsb: float = 0.0  # the output register's LSB, deg/s (0: not quantized)
    line_amp: float = 0.0  # a periodic line's amplitude at the output, deg/s (0: none)
    line_freq: float = 0.0  # its frequency, Hz

    def describe(self) -> str:
        parts = []
        if self.Q:
            parts.append(f"Q {self.Q * 1e3:.3g} mdeg")
        parts.append(f"N {self.N * 60:.3g} deg/√h")
        if self.B:
            parts.append(f"B {self.B / DEG_H:.3g} deg/h")
        if self.K:
            parts.append(f"K {self.K * DEG_S_RT_S_TO_DEG_H_RT_H:.3g} deg/h/√h")
        if self.gm_sigma:
            parts.append(f"GM σ {self.gm_sigma / DEG_H:.3g} deg/h, τc {self.gm_tau_c:g} s")
        if self.line_amp:
            parts.append(f"a line of {self.line_amp:.3g} deg/s at {self.line_freq:g} Hz")
        return ", ".join(parts)

    def precision_limit(self, n: int, fs: float) -> dict[str, float]:
        """The Whittle Cramér-Rao bound on the relative spread of each term (names as in the table)."""
        gms = [(self.gm_sigma, self.gm_tau_c)] if self.gm_sigma else []
        limit = precision_limit(n, fs, Q=self.Q, N=self.N, B=self.B, K=self.K, gauss_markov=gms)
        return {key.replace("GM1 ", "GM "): value for key, value in limit.items()}

    def record(self, n: int, fs: float, seed: int) -> np.ndarray:
        if self.chain:
            return output_chain(self, n, fs, seed)
        rng = np.random.default_rng([20261215, seed, sum(map(ord, self.name))])
        rate = white_noise(n, fs, self.N, rng=rng)
        if self.Q:
            phase = self.Q * rng.standard_normal(n + 1)  # white phase noise: σ² = 3Q²/τ²
            rate += np.diff(phase) * fs
        if self.B:
            rate += flicker_noise(n, fs, self.B, rng=rng)
        if self.K:
            rate += random_walk_noise(n, fs, self.K, rng=rng)
        if self.gm_sigma:
            rate += gauss_markov_noise(n, fs, self.gm_sigma, self.gm_tau_c, rng=rng)
        if self.line_amp:  # a bench's periodic disturbance, of random phase
            rate += self.line_amp * np.sin(2 * np.pi * self.line_freq * np.arange(n) / fs + rng.uniform(0, 2 * np.pi))
        return rate


def output_chain(case: "Case", n: int, fs: float, seed: int) -> np.ndarray:
    """A MEMS part's output: the terms made at a higher internal rate, low-pass filtered, decimated, quantized.

    ``bartlett8``: made at 8×fs, a 15-tap Bartlett (triangular) FIR of unit DC gain (Analog Devices parts), every
    8th sample kept. ``butter4``: made at 4×fs, a 2nd-order Butterworth low-pass at a quarter of the output rate
    (fs/4, a consumer part's DLPF), every 4th sample kept. Then rounded to ``case.lsb``. The terms' long-τ Allan
    variance is unchanged (unit DC gain); the first τ fall below the white line.
    """
    import scipy.signal

    factor, (b, a) = chain_filter(case.chain, fs)
    fast = Case(case.name, Q=case.Q, N=case.N, B=case.B, K=case.K, gm_sigma=case.gm_sigma, gm_tau_c=case.gm_tau_c,
                line_amp=case.line_amp, line_freq=case.line_freq).record(n * factor + 64, fs * factor, seed)
    out = scipy.signal.lfilter(b, a, fast)[64::factor][:n]
    return np.round(out / case.lsb) * case.lsb if case.lsb else out


def chain_filter(chain: str, fs: float) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
    """``(factor, (b, a))``: an output chain's decimation factor and its low-pass filter at the internal rate."""
    import scipy.signal

    if chain == "bartlett8":
        h = scipy.signal.windows.bartlett(17)[1:-1]
        return 8, (h / h.sum(), np.array([1.0]))
    if chain == "butter4":
        factor = 4
        return factor, scipy.signal.butter(2, (fs / 4.0) / (fs * factor / 2.0))
    raise ValueError(f"unknown output chain {chain!r}")


def chain_white_gain(chain: str, fs: float) -> float:
    """The output's low-frequency white level over the internal one, N²_out/N²: 1 plus what decimation aliases.

    White noise of N² (units²·s) at the internal rate D·fs, filtered by h and decimated by D, has at the output
    a spectrum near 0 Hz of N²·Σ_k |H(k·fs)|² (k over every alias of 0 Hz): in the time domain
    D·(r[0] + 2 Σ_l r[l·D]) with r the filter's autocorrelation. The Bartlett FIR (two 8-sample boxcars
    convolved) has double zeros at every k·fs, so its gain is 1; the Butterworth's is 1.0031 (N +0.16 %).
    """
    import scipy.signal

    factor, (b, a) = chain_filter(chain, fs)
    impulse = np.zeros(max(4096, 64 * factor))
    impulse[0] = 1.0
    h = scipy.signal.lfilter(b, a, impulse)
    r = np.correlate(h, h, "full")[h.size - 1:]
    return float(factor * (r[0] + 2.0 * r[factor::factor].sum()))


CASES = (
    Case("white+flicker+RRW", N=0.15 / 60, B=5.0 * DEG_H, K=25.0 / DEG_S_RT_S_TO_DEG_H_RT_H),
    Case("white+flicker+RRW, K 20", N=0.2 / 60, B=8.0 * DEG_H, K=20.0 / DEG_S_RT_S_TO_DEG_H_RT_H),
    Case("+ Gauss-Markov", N=0.15 / 60, B=5.0 * DEG_H, K=25.0 / DEG_S_RT_S_TO_DEG_H_RT_H, gm_sigma=10.0 * DEG_H,
         gm_tau_c=30.0),
    Case("quantization+white+flicker+RRW", Q=3e-4, N=0.15 / 60, B=5.0 * DEG_H, K=25.0 / DEG_S_RT_S_TO_DEG_H_RT_H),
    # Output chains (issue 19): a MEMS-grade gyro whose output noise is about 2 LSB of its register (σ ≈ 0.2 deg/s per
    # sample after the filter, LSB 0.1 deg/s).
    Case("Bartlett ×8 chain, LSB 0.1", N=1.5 / 60, B=30.0 * DEG_H, K=60.0 / DEG_S_RT_S_TO_DEG_H_RT_H,
         gm_sigma=50.0 * DEG_H, gm_tau_c=20.0, chain="bartlett8", lsb=0.1),
    Case("Butterworth ×4 chain, LSB 0.1", N=1.5 / 60, B=30.0 * DEG_H, K=60.0 / DEG_S_RT_S_TO_DEG_H_RT_H,
         gm_sigma=50.0 * DEG_H, gm_tau_c=20.0, chain="butter4", lsb=0.1),
    # A periodic line on a quantized output chain (the ADIS16405 accelerometers' case: a line near 0.55 Hz whose
    # amplitude is about twice N in √s, on an output a couple of LSB wide).
    Case("Bartlett ×8 chain, LSB 0.1, line 0.55 Hz", N=1.5 / 60, B=30.0 * DEG_H, K=60.0 / DEG_S_RT_S_TO_DEG_H_RT_H,
         chain="bartlett8", lsb=0.1, line_amp=0.05, line_freq=0.55),
)


@dataclass
class Tally:
    ratio: list = field(default_factory=list)
    covered: list = field(default_factory=list)
    resolved: int = 0


def _rows(tallies: dict, peer_ratios: dict, limit: dict, seeds: int) -> list[dict]:
    """One row per tallied term: share resolved, bias, spread and coverage, beside the peer's bias and spread
    and the Whittle bound.
    """
    rows = []
    for name, tally in tallies.items():
        ratio = np.array(tally.ratio)
        peer = np.array(peer_ratios.get(name, []))
        rows.append({
            "peer_bias": float(peer.mean() - 1.0) if peer.size else math.nan,
            "peer_spread": float(peer.std(ddof=1)) if peer.size > 1 else math.nan,
            "term": name,
            "resolved": tally.resolved / seeds,
            "bias": float(ratio.mean() - 1.0) if ratio.size else math.nan,
            "spread": float(ratio.std(ddof=1)) if ratio.size > 1 else math.nan,
            "limit": limit.get(name, math.nan),
            "coverage": float(np.mean(tally.covered)) if tally.covered else math.nan,
        })
    return rows


def _truth(case: Case, fs: float) -> dict[str, float]:
    # The white level a filter sees at the output: the internal N² with what the chain's decimation aliases onto
    # 0 Hz (chain_white_gain), plus the register's rounding, white at q²/12 per sample (N² += q²τ0/12).
    gain = chain_white_gain(case.chain, fs) if case.chain else 1.0
    n_out = math.sqrt(gain * case.N**2 + case.lsb**2 / (12.0 * fs))
    return {"Q": case.Q, "N": n_out, "B": case.B, "K": case.K}


def one_record(case: Case, seed: int, n: int, fs: float) -> dict:
    """One seeded record through the chapter's path (lines from the spectrum, then the model): what the tallies need."""
    rate = case.record(n, fs, seed)
    truth = _truth(case, fs)
    peer = {name: value / truth[name] for name, value in _peer(rate, fs).items() if truth.get(name)}
    lines = find_periodic_lines(rate, fs)
    result = allan_deviation(rate, fs, taus="dense", noise_model="auto")
    start = time.perf_counter()
    model = fit_selected_model(result, fs=fs, lines=lines)
    seconds = time.perf_counter() - start
    terms = {name: (term.value, term.lower, term.upper) for name, term in model.terms.items()}
    gm = min(model.gauss_markov, key=lambda g: abs(math.log(g.tau_c_s / case.gm_tau_c)), default=None) \
        if case.gm_sigma else None
    gm = None if gm is None else (gm.value, gm.lower, gm.upper, gm.tau_c_s, gm.tau_c_lower_s, gm.tau_c_upper_s)
    line = None
    if case.line_amp:
        fitted = min(model.lines, key=lambda x: abs(x.freq_hz - case.line_freq), default=None)
        if fitted is not None and abs(fitted.freq_hz - case.line_freq) < 0.01:
            line = (fitted.value, fitted.lower, fitted.upper)
    return {"peer": peer, "seconds": seconds, "adequate": bool(model.fit_quality.adequate),
            "selected": next(c.name for c in model.candidates if c.selected), "terms": terms, "gm": gm,
            "lines_found": len(lines), "line": line}


def _job(task):
    case, seed, n, fs = task
    return one_record(case, seed, n, fs)


def records(case: Case, seeds: int, n: int, fs: float, jobs: int) -> list[dict]:
    """:func:`one_record` for every seed, in seed order, on ``jobs`` processes."""
    tasks = [(case, seed, n, fs) for seed in range(seeds)]
    if jobs <= 1:
        return [_job(t) for t in tasks]
    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        return pool.map(_job, tasks, chunksize=1)


def _tally_record(rec: dict, case: Case, truth: dict, tallies: dict) -> tuple[dict, bool]:
    """Add one record's estimates to ``tallies``; its (|error|, covered) per true term, and whether its GM was found."""
    gm_found = False
    checks = {}
    for name, value in truth.items():
        if not value:
            continue
        tally = tallies[name]
        if name not in rec["terms"]:
            checks[name] = (False, False)
            continue
        est, lo, hi = rec["terms"][name]
        tally.resolved += 1
        tally.ratio.append(est / value)
        hit = lo <= value <= hi
        tally.covered.append(hit)
        checks[name] = (abs(est / value - 1.0), hit)
    if case.line_amp and rec["line"] is not None:
        est, lo, hi = rec["line"]
        tallies["line A"].resolved += 1
        tallies["line A"].ratio.append(est / case.line_amp)
        tallies["line A"].covered.append(lo <= case.line_amp <= hi)
    if case.gm_sigma:
        gm = rec["gm"]
        if gm is not None and abs(math.log(gm[3] / case.gm_tau_c)) < math.log(3.0):
            for key, (est, lo, hi), true in (("GM σ", gm[:3], case.gm_sigma),
                                             ("GM τc", gm[3:], case.gm_tau_c)):
                tallies[key].resolved += 1
                tallies[key].ratio.append(est / true)
                tallies[key].covered.append(lo <= true <= hi)
        found = gm is not None and abs(gm[3] / case.gm_tau_c - 1.0) <= 0.5
        gm_found = found or not rec["adequate"]
    return checks, gm_found


def run_case(case: Case, seeds: int, hours: float, fs: float, jobs: int = 1) -> dict:
    n = int(round(hours * 3600 * fs))
    truth = _truth(case, fs)
    tallies = {name: Tally() for name, value in truth.items() if value}
    if case.gm_sigma:
        tallies["GM σ"] = Tally()
        tallies["GM τc"] = Tally()
    if case.line_amp:
        tallies["line A"] = Tally()
    fit_seconds, within, n_adequate, gm_ok, bounds_hold = [], [], 0, 0, []
    selected = collections.Counter()
    peer_ratios = collections.defaultdict(list)
    false_lines = 0
    for rec in records(case, seeds, n, fs, jobs):
        for name, ratio in rec["peer"].items():
            peer_ratios[name].append(ratio)
        fit_seconds.append(rec["seconds"])
        n_adequate += rec["adequate"]
        selected[rec["selected"]] += 1
        false_lines += bool(rec["lines_found"]) and not case.line_amp
        checks, gm_found = _tally_record(rec, case, truth, tallies)
        gm_ok += gm_found
        within.append(checks)
        bounds_hold.append([hit for _, hit in checks.values()])
    limit = case.precision_limit(n, fs)
    rows = _rows(tallies, peer_ratios, limit, seeds)

    def share(name, limit):
        return float(np.mean([c.get(name, (False, False))[0] is not False and c[name][0] <= limit for c in within]))

    done = {
        "N within 5 %": share("N", 0.05),
        "adequate": n_adequate / seeds,
        "bounds hold the truth (all terms)": float(np.mean([np.mean(h) if h else 0.0 for h in bounds_hold])),
    }
    if case.B:
        done["B within 15 %"] = share("B", 0.15)
    if case.K:
        done["K resolved and within 35 %"] = share("K", 0.35)
    if case.gm_sigma:
        done["GM found (τc within 50 %) or adequate = false"] = gm_ok / seeds
    if case.line_amp:
        done["line found and its amplitude within 10 %"] = share_of(tallies["line A"], 0.10, seeds)
    else:
        done["no line found (false alarm)"] = 1.0 - false_lines / seeds
    # The best share within 35 % that any unbiased estimator reaches: ln(K̂/K) normal with the Whittle bound's sd.
    best_k = float(scipy.stats.norm.cdf(math.log(1.35) / limit["K"])
                   - scipy.stats.norm.cdf(math.log(0.65) / limit["K"])) if case.K else math.nan
    return {"case": case, "rows": rows, "done": done, "best_k_within": best_k, "selected": selected.most_common(3),
            "fit_s": float(np.median(fit_seconds)),
            "fit_s_max": float(np.max(fit_seconds))}


def share_of(tally: Tally, limit: float, seeds: int) -> float:
    """The share of all ``seeds`` records whose estimate was found and lies within ``limit`` of the truth."""
    return sum(abs(r - 1.0) <= limit for r in tally.ratio) / seeds


def k_target(best: float) -> float:
    """The share of records with K within 35 % required: 90 %, or 5 points under what the Whittle bound allows."""
    return min(0.9, best - 0.05) if math.isfinite(best) else 0.9


def check(outcomes: list[dict]) -> list[str]:
    """Targets missed (empty when all are met)."""
    failures = []
    for outcome in outcomes:
        name = outcome["case"].name
        for row in outcome["rows"]:
            if row["resolved"] == 0:
                continue
            if not 0.55 <= row["coverage"] <= 0.85:
                failures.append(f"{name}: {row['term']} coverage {row['coverage']:.0%} outside 55–85 %")
            limit = {"N": 0.05, "B": 0.10, "K": 0.10}.get(row["term"])
            if limit is not None and abs(row["bias"]) >= limit:
                failures.append(f"{name}: {row['term']} bias {row['bias']:+.1%} not under {limit:.0%}")
        done = outcome["done"]
        for key, floor in (("N within 5 %", 0.95), ("B within 15 %", 0.9),
                           ("K resolved and within 35 %", k_target(outcome["best_k_within"])),
                           ("bounds hold the truth (all terms)", 0.5),
                           ("GM found (τc within 50 %) or adequate = false", 0.95),
                           ("line found and its amplitude within 10 %", 0.9), ("no line found (false alarm)", 0.99)):
            if key in done and done[key] < floor:
                failures.append(f"{name}: {key} in {done[key]:.0%} of records (target ≥ {floor:.0%})")
    return failures


def _peer(rate: np.ndarray, fs: float) -> dict[str, float]:
    """The PyPI ``allan-variance`` estimator (relative-error weighted NNLS of the five IEEE 952 terms),
    when installed.
    """
    try:
        import allan_variance
    except ImportError:
        return {}
    tau, avar = allan_variance.compute_avar(rate, 1.0 / fs)
    params, _ = allan_variance.estimate_parameters(tau, avar)
    return {"Q": float(params["quantization"]), "N": float(params["white"]), "B": float(params["flicker"]),
            "K": float(params["walk"])}


def peer_markdown(outcomes: list[dict]) -> list[str]:
    """The peer table: our bias and spread beside ``allan-variance``'s on the same records (empty without it)."""
    rows = [(o["case"].name, r) for o in outcomes for r in o["rows"] if math.isfinite(r.get("peer_bias", math.nan))]
    if not rows:
        return []
    lines = ["", "Peer on the same records: the PyPI `allan-variance` estimator (relative-error weighted NNLS of the "
             "five IEEE 952 terms). |error| is the root-mean-square of estimate/truth − 1.", "",
             "| case | term | ours bias | ours spread | ours |error| | peer bias | peer spread | peer |error| | ours "
             "no larger |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in rows:
        ours = math.hypot(r["bias"], r["spread"] if math.isfinite(r["spread"]) else 0.0)
        peer = math.hypot(r["peer_bias"], r["peer_spread"] if math.isfinite(r["peer_spread"]) else 0.0)
        lines.append(f"| {name} | {r['term']} | {r['bias']:+.1%} | {r['spread']:.1%} | {ours:.1%} | "
                     f"{r['peer_bias']:+.1%} | {r['peer_spread']:.1%} | {peer:.1%} | {'yes' if ours <= peer else 'no'} "
                     "|")
    return lines


def _percent(value: float) -> str:
    """A share as "12.3%", or "—" where there is none (a term the Whittle bound does not cover, such as a line)."""
    return f"{value:.1%}" if math.isfinite(value) else "—"


def markdown(outcomes: list[dict], seeds: int, hours: float, fs: float, failures: list[str]) -> str:
    lines = [
        "# Noise-model validation (Monte Carlo)",
        "",
        f"Written by `make validate` (`bench/validate_noise_model.py --seeds {seeds} --hours {hours:g} --fs {fs:g}`).",
        f"Each case: {seeds} seeded synthetic gyro records of {hours:g} h at {fs:g} Hz with known terms, through",
        "`allan_deviation(rate, fs, taus=\"dense\", noise_model=\"auto\")` and `fit_selected_model` (the chapter's "
        "path).",
        "Bias and spread are the mean − 1 and the standard deviation of estimate/truth over the records where the term",
        "was selected; coverage is the share of those records whose 68 % interval holds the truth",
        "(target 55–85 %; bias under 5 % for N, under 10 % for B and K). A term's bias is conditional on its",
        "selection: a record whose random walk happens to come out small over 5 h drops K (the criterion prefers the",
        "smaller model, or a Gauss-Markov term takes the long end), which lifts the mean of the records that keep it.",
        "",
        "The Whittle bound is the smallest relative spread any unbiased estimator can reach on such a record",
        "(`precision_limit`: the Cramér-Rao bound from the periodogram's Fisher information); spread against it is",
        "the estimator's efficiency. Where the bound itself puts K outside ±35 % too often (a weak random walk under",
        "a high floor), the target for \"K resolved and within 35 %\" is 5 points under the share the bound allows.",
        "",
        "| case | term | selected | bias | spread | Whittle bound | 68 % coverage |",
        "|---|---|---|---|---|---|---|",
    ]
    for outcome in outcomes:
        for row in outcome["rows"]:
            lines.append(
                f"| {outcome['case'].name} | {row['term']} | {row['resolved']:.0%} | {row['bias']:+.1%} | "
                f"{row['spread']:.1%} | {_percent(row['limit'])} | {row['coverage']:.0%} |"
            )
    lines += ["", "Acceptance checks (share of records):", ""]
    for outcome in outcomes:
        best = outcome["best_k_within"]
        checks = "; ".join(
            f"{k}: {v:.0%}" + (f" (the Whittle bound allows {best:.0%})" if k.startswith("K ") and math.isfinite(best)
                               else "")
            for k, v in outcome["done"].items()
        )
        often = ", ".join(f"{name} ×{count}" for name, count in outcome["selected"])
        lines.append(f"- **{outcome['case'].name}** ({outcome['case'].describe()}): {checks}; selected most often: "
                     f"{often}; fit with selection {outcome['fit_s']:.2f} s median, {outcome['fit_s_max']:.2f} s max "
                     f"per channel (on a shared machine).")
    lines += peer_markdown(outcomes)
    lines += ["", "Result: " + ("all targets met." if not failures else "targets missed: " + "; ".join(failures)), ""]
    return "\n".join(lines)


README_START = "<!-- noise-model-validation: written by make validate -->"
README_END = "<!-- end noise-model-validation -->"


def main_table(text: str) -> list[str]:
    """The lines of the first markdown table of ``text`` (the bias, spread and coverage table; not the peer's)."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("|")), len(lines))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start:end]


def _update_readme(path: Path, text: str) -> None:
    """Replace the table between the README's markers (left alone when the markers are absent)."""
    if not path.exists():
        return
    readme = path.read_text(encoding="utf-8")
    if README_START not in readme or README_END not in readme:
        print(f"{path}: no noise-model-validation markers; README not updated")
        return
    table = "\n".join(main_table(text))
    head, rest = readme.split(README_START, 1)
    _, tail = rest.split(README_END, 1)
    path.write_text(f"{head}{README_START}\n{table}\n{README_END}{tail}", encoding="utf-8")
    print(f"updated the table in {path}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200, help="records per case (default 200: a share of records is "
                                                               "then known to about ±3 points)")
    parser.add_argument("--hours", type=float, default=5.0, help="record length, h (default 5)")
    parser.add_argument("--fs", type=float, default=100.0, help="sampling rate, Hz (default 100)")
    parser.add_argument("--cases", default="all", help="comma-separated case numbers (1-based) or 'all'")
    parser.add_argument("--out", default="imuchar_helpers/data/noise_model_validation.md", help="markdown table to "
                                                                                                "write ('' for none)")
    parser.add_argument("--readme", default="docs/methods/validation.md", help="page whose marked table is updated ('' "
                                                                               "for none)")
    parser.add_argument("--jobs", type=int, default=2, help="processes (default 2: one per core of a 2-core machine)")
    args = parser.parse_args(argv)
    chosen = CASES if args.cases == "all" else tuple(CASES[int(i) - 1] for i in args.cases.split(","))
    outcomes = []
    for case in chosen:
        start = time.perf_counter()
        outcome = run_case(case, args.seeds, args.hours, args.fs, args.jobs)
        outcomes.append(outcome)
        print(f"{case.name} ({case.describe()}): {time.perf_counter() - start:.0f} s", flush=True)
        for row in outcome["rows"]:
            print(f"  {row['term']:6s} selected {row['resolved']:4.0%}  bias {row['bias']:+6.1%}  "
                  f"spread {row['spread']:5.1%} (bound {row['limit']:5.1%})  coverage {row['coverage']:4.0%}")
        print("  " + "; ".join(f"{k}: {v:.0%}" for k, v in outcome["done"].items())
              + (f" (the Whittle bound allows {outcome['best_k_within']:.0%} within 35 %)"
                 if math.isfinite(outcome["best_k_within"]) else ""))
        print("  models selected most often: " + ", ".join(f"{name} ×{count}" for name, count in outcome["selected"]))
    failures = check(outcomes)
    text = markdown(outcomes, args.seeds, args.hours, args.fs, failures)
    if args.out:
        path = Path(args.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")
    if args.readme:
        _update_readme(Path(args.readme), text)
    for failure in failures:
        print("MISSED: " + failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
