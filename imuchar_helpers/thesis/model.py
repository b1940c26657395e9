"""The thesis's Simulink gyro run (Young 2015, sec. 4.4), redone, and the test of its reported mean: chapter 5's part.

Only for runs with ``thesis = true``: chapter 5 shows this section through
:meth:`~imuchar_helpers.chapters.context.ChapterContext.plugin_part`, and on any
other run none of it is computed. The Simulink model is :mod:`imuchar_helpers.thesis.simulink`, the test of its
mean :mod:`imuchar_helpers.thesis.mean`; this module redoes the run and writes the chapter's tables and sentences.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from imuchar_helpers.analysis.allan import AllanResult, allan_deviation
from imuchar_helpers.analysis.gyro_model import ARW_PER_N, SimulatedGyro
from imuchar_helpers.analysis.noise_terms import report_terms, slope_method
from imuchar_helpers.chapters.model import ADEV_NOISE_MODEL, ADEV_TAUS, CONFIDENCE, TERMS, DeviceModel
from imuchar_helpers.thesis.mean import ThesisMeanExplanation, explain_thesis_mean
from imuchar_helpers.thesis.published import published
from imuchar_helpers.thesis.simulink import THESIS_SIMULINK_MEAN_DEG_S, thesis_simulink_epson
from imuchar_helpers.units import AXES


@dataclass(frozen=True, eq=False)
class ThesisReplication:
    """The thesis's 5 h Simulink run of the Epson, redone, and the test of its mean.

    Attributes
    ----------
    sim : SimulatedGyro
        The record (deg/s).
    adev : AllanResult
        Its Allan deviation (3 channels).
    terms : tuple of TermSet
        Slope-method terms of x, y, z.
    explanation : ThesisMeanExplanation
        From :func:`imuchar_helpers.thesis.mean.explain_thesis_mean`.
    """

    sim: SimulatedGyro
    adev: AllanResult
    terms: tuple
    explanation: ThesisMeanExplanation

    def metrics(self) -> dict:
        """The ``thesis_replication`` metrics."""
        ex = self.explanation
        white = next(h for h in ex.hypotheses if h.name == "white_noise")
        return {
            "thesis_mean_deg_s": THESIS_SIMULINK_MEAN_DEG_S,
            "simulated_mean_deg_s": {axis: float(v) for axis, v in zip(AXES, np.mean(self.sim.rate_deg_s, axis=0))},
            "simulated_std_deg_s": {axis: float(v) for axis, v in zip(AXES, np.std(self.sim.rate_deg_s, axis=0,
                                                                                   ddof=1))},
            "seed": self.sim.seed,
            "duration_s": self.sim.duration_s,
            "fs_hz": self.sim.fs_hz,
            "arw_recovered_deg_rt_hr": {axis: report_terms(t)["arw_deg_rt_hr"].value
                                        for axis, t in zip(AXES, self.terms)},
            "standard_error_of_mean_deg_s": white.mean_scale_deg_s,
            "z_score_of_thesis_mean": white.z_score,
            "arw_needed_for_thesis_mean_deg_rt_hr": white.level_for_observed,
            "monte_carlo_std_of_means_deg_s": ex.simulated_mean_std_deg_s,
            "consistent_mechanisms": [h.name for h in ex.hypotheses if h.verdict == "consistent"],
            "explanation": ex.to_dict(),
        }


def thesis_replication(*, seed: int, n_seeds: int = 20) -> ThesisReplication:
    """Redo the thesis's stationary 5 h, 20 Hz Simulink run of the Epson and test its −0.045 deg/s mean.

    Parameters
    ----------
    seed : int
        Seed of the record shown.
    n_seeds : int
        Monte Carlo records behind the check of the mean's standard error.
    """
    sim = thesis_simulink_epson(seed=seed)
    adev = allan_deviation(sim.rate_deg_s, sim.fs_hz, taus=ADEV_TAUS, noise_model=ADEV_NOISE_MODEL,
                           confidence=CONFIDENCE)
    terms = tuple(slope_method(adev, rate_unit="deg/s", channel=i) for i in range(3))
    return ThesisReplication(sim, adev, terms, explain_thesis_mean(n_seeds=n_seeds))


def thesis_mean_table(explanation: ThesisMeanExplanation) -> pd.DataFrame:
    """The mechanisms tested for the thesis's mean, without the long descriptions (see :func:`thesis_mean_list`)."""
    table = explanation.table()
    table["level tested"] = [
        "none published" if pd.isna(v) else f"{v:.4g} {u}" for v, u in zip(table["assumed_level"], table["level_unit"])
    ]
    table["level needed"] = [f"{v:.4g} {u}" for v, u in zip(table["level_for_observed"], table["level_unit"])]
    table = table.rename(columns={"name": "mechanism", "in_thesis_model": "in the thesis's model", "basis": "basis",
                                  "mean_scale_deg_s": "std error or offset (deg/s)", "z_score": "|mean| / std error"})
    return table[["mechanism", "in the thesis's model", "kind", "basis", "level tested", "std error or offset (deg/s)",
                  "|mean| / std error", "level needed", "verdict"]].set_index("mechanism")


def thesis_mean_list(explanation: ThesisMeanExplanation) -> str:
    """The mechanisms' descriptions as a Markdown list."""
    return "\n".join(f"- **{h.name}** ({h.basis}): {h.description}." for h in explanation.hypotheses)


def thesis_replication_sentence(rep: ThesisReplication) -> str:
    """What the redone Simulink run shows, from its numbers."""
    mean = np.mean(rep.sim.rate_deg_s, axis=0)
    std = np.std(rep.sim.rate_deg_s, axis=0, ddof=1)
    arw = [report_terms(t)["arw_deg_rt_hr"] for t in rep.terms]
    arw_text = ", ".join(
        f"{axis} {t.value:.4g} [{t.lower:.4g}, {t.upper:.4g}]" if t.value is not None else f"{axis} not resolved"
        for axis, t in zip(AXES, arw)
    )
    put_in = rep.sim.params.arw_deg_rt_hr[0]
    return (
        f"The redone record ({rep.sim.duration_s / 3600:.3g} h at {rep.sim.fs_hz:g} Hz, seed {rep.sim.seed}) has means "
        f"{', '.join(f'{m:+.2e}' for m in mean)} deg/s and standard deviations {', '.join(f'{s:.4g}' for s in std)} "
        f"deg/s (x, y, z); white noise of ARW {put_in:g} deg/√h at {rep.sim.fs_hz:g} Hz should have a std of "
        f"{put_in / ARW_PER_N * math.sqrt(rep.sim.fs_hz):.4g} deg/s. The slope method reads back ARW {arw_text} deg/√h "
        f"({100 * CONFIDENCE:.0f} % bounds). Its Allan curve is a single −½ line: the model as described holds no term "
        f"that could flatten it or turn it up."
    )


def thesis_comparison_table(models: Sequence[DeviceModel]) -> pd.DataFrame | None:
    """The thesis's Table 2 (published Allan values and datasheet) beside the measured set used here;
    None if no device is in it.
    """
    table2 = published()["table2"]
    rows = []
    for model in models:
        if model.device not in table2:
            continue
        pub = table2[model.device]
        for key, pub_key, sheet_key in (("arw_deg_rt_hr", "arw_deg_rt_hr", "datasheet_arw_deg_rt_hr"),
                                        ("bias_instability_deg_hr", "bias_instability_deg_hr",
                                         "datasheet_bias_instability_deg_hr")):
            for i, axis in enumerate(AXES):
                entry = model.measured_terms[axis][key]
                rows.append({"device": model.device, "term": f"{TERMS[key][1]} ({TERMS[key][2]})", "axis": axis,
                             "thesis Table 2": pub[pub_key][i],
                             "datasheet (thesis)": pub[sheet_key] if i == 0 else np.nan,
                             "this run, in the measured model": entry.get("value")})
    if not rows:
        return None
    return pd.DataFrame(rows).set_index(["device", "term", "axis"])


def thesis_summary_line(rep: ThesisReplication) -> str:
    """The summary's line on the thesis's reported mean, from the explanation's numbers."""
    white = next(h for h in rep.explanation.hypotheses if h.name == "white_noise")
    consistent = [h.name for h in rep.explanation.hypotheses if h.verdict == "consistent"]
    return (
        f"- The thesis's model as described gives a record mean with a standard error of {white.mean_scale_deg_s:.2g} "
        f"deg/s over {rep.sim.duration_s / 3600:.3g} h; its reported {THESIS_SIMULINK_MEAN_DEG_S:+.3g} deg/s is "
        f"{white.z_score:.0f} standard errors away, so it did not come from that model. "
        + (f"Of the mechanisms tested, only {', '.join(consistent)} gives that number at the stated levels (an "
           f"inference about a diagram the thesis does not publish)." if consistent else "None of the mechanisms "
                                                                                         "tested gives that number.")
    )
