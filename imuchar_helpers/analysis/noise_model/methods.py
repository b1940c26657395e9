"""The report's methods note on the noise model, with the validation tables ``make validate`` writes.

The tables are package data (``imuchar_helpers/data/``); the estimator itself is described in
``docs/methods/noise-model.md``.
"""

from __future__ import annotations

from pathlib import Path

#: The Monte Carlo table written by ``make validate`` (bench/validate_noise_model.py).
VALIDATION_PATH = Path(__file__).resolve().parents[2] / "data" / "noise_model_validation.md"
#: The real-parts table written by ``bench/validate_real_parts.py`` (three ADIS16405 units and the phone).
REAL_PARTS_PATH = Path(__file__).resolve().parents[2] / "data" / "real_parts_validation.md"


def methods_note() -> str:
    """Markdown for a report's methods note: the estimator in a paragraph and the measured bias/coverage table.

    The table is the one ``make validate`` last wrote to ``VALIDATION_PATH``
    (``imuchar_helpers/data/noise_model_validation.md``); without it the note
    says that the validation has not been run.
    """
    text = (
        "**Noise model.** The IEEE Std 952 terms (Q, N, B, K, R) and up to two first-order Gauss-Markov processes "
        "are fitted to the whole reliable Allan curve by generalized least squares on ln AVAR: each point's variance "
        "from Greenhall's equivalent degrees of freedom at the model's own noise type, the correlation between "
        "overlapping estimates at different τ from the model's spectrum. Every combination of terms is tried and "
        "a term is kept only where a likelihood-ratio test at the 5 % level supports it (a variance tested at zero, "
        "on the edge of its range); the model so chosen is published, its χ² against the measured curve says "
        "whether it fits, and τ ranges where the data leave the model's band are named. The overbound "
        "inflates white noise, random walk and the Gauss-Markov terms just enough to lie above the measured upper "
        "confidence bound at every τ (a linear programme with each column scaled by its own size; its tightness, "
        "the largest ratio of its ADEV to that bound, is published).\n\n"
        "**Real parts: the output chain.** A MEMS part filters and decimates before its output register, so the "
        "first τ of its curve lie below the white line. The Gauss-Markov terms are the sampled AR(1) process "
        "(exact for correlation times below one sample, as in the GMWM of Guerrier et al. 2013 and Stebler et al. "
        "2014), with τc from a fifth of a sample to a third of the record and up to two of them (three on request); "
        "one whose τc is "
        "below the fitted range is the sensor's band-limited white noise, counted in N, which is therefore the "
        "white level where the −½ slope holds. The fitted range starts where the curve, after falling slower than "
        "τ^−½, first follows −½ for a quarter decade (the chapter says where). Where no candidate reaches χ²/dof, "
        "a model-discrepancy variance per point (DerSimonian and Laird 1986) keeps the most precise τ from deciding "
        "the fit alone and widens the intervals. No published value or interval exceeds the curve's model-free "
        "limits (B ≤ floor/0.6643; N, K, R no higher than σ(τ) allows); where the model leaves the measured band "
        "by more than 25 %, the slope method's readings are published, labelled so, with no verdict from the model "
        "(`noise_model.trust` and `noise_model.published` in metrics.json).\n\n"
        "**Periodic lines.** A line in the spectrum (a bench or table mode, a pump, the mains) makes a hump in the "
        "Allan deviation near τ ≈ 0.37/f that no noise term makes. Lines are found in a Welch spectrum (a bin "
        "against the median of its neighbours, at a false-alarm level of 10⁻³ over all bins) and each is fitted "
        "beside the noise terms with its known frequency (IEEE 952's sinusoidal term, sampled form), so that N, B "
        "and the Gauss-Markov terms are read without it. A line is no noise a filter models: it is drawn and "
        "tabled, written under `noise_model.periodic_lines`, left as fitted by the overbound and carried by no "
        "export.\n\n"
    )
    real = ""
    if REAL_PARTS_PATH.exists():
        body = REAL_PARTS_PATH.read_text(encoding="utf-8")
        real = "\n" + (body.split("\n", 1)[1].lstrip() if body.startswith("# ") else body)
    if VALIDATION_PATH.exists():
        body = VALIDATION_PATH.read_text(encoding="utf-8")
        return (text + body.split("\n", 1)[1].lstrip() if body.startswith("# ") else text + body) + real
    return text + "(The Monte Carlo validation has not been run here: `make validate` writes its table.)\n"
