"""The thesis's errata, decided once: which published cell each one concerns, and its words in each place.

Chapter 2's Table 2 comparison and the front page's table of every published number both mark the thesis's ARW
cells; :func:`arw_erratum` says which erratum a cell carries, and each place words it at its own length.
"""

from __future__ import annotations

#: The erratum of a Table 2 ARW cell, in chapter 2's table (``"chapter"``) and in a front-page cell (``"front_page"``).
ARW_ERRATA = {
    "formula_a2": {"chapter": "thesis formula A2 (√(τ·60)) is garbled; here ARW = 60·N",
                   "front_page": "thesis formula A2 garbled; ARW = 60·N"},
    "epson_z": {"chapter": "thesis value ~10× its x and y with the same std: a reading error",
                "front_page": "thesis value ~10× its x and y: a reading error"},
}
#: Table 4's std columns 1–3, headed with the sine sweep's levels.
TABLE4_HEADERS = "thesis column headed 1/8G, 1/4G, 1/2G by mistake"

#: The thesis's method errors, in the project's words, for the front page: (short name, what and why).
ERRATA = (
    ("ARW formula A2", "The thesis's ARW = √(τ·60) is garbled. N is the −½-slope line at τ = 1 s; with rates in deg/s, "
                       "ARW in deg/√h is 60·N."),
    ("Epson z ARW", "Table 2's 0.8686 deg/√h is about ten times the Epson's x and y while its std matches theirs: "
                    "almost certainly a reading error."),
    ("std against ARW", "For white rate noise σ ≈ N·√fs. The Epson's 0.012 deg/s at 20 Hz implies ARW ≈ 0.16 deg/√h, "
                        "not Table 2's 0.071; the SBG's 0.0486 implies ≈ 0.65, not 0.33. The thesis never checked."),
    ("constant dt", "The angle drift was integrated with a fixed 0.05 s while the real steps were 51 ± 12 ms; the "
                    "project integrates over the real timestamps."),
    ("uniform sampling", "Allan variance assumes a uniform grid; the jittered steps were not treated. The Allan "
                         "chapter states its treatment and shows the effect."),
    ("PSD units", "Spectra were raw fft magnitudes, without units. The project uses Welch's one-sided density in "
                  "(deg/s)²/Hz and g²/Hz."),
    ("Nyquist", "At ~20 Hz nothing above ~10 Hz is seen: a 2 Hz–2 kHz excitation aliases or is filtered inside the "
                "IMU. The thesis's PSD figures of the table are control spectra, not IMU data."),
    ("row ranges", "Runs were cut by hard-coded row numbers; the project finds them from the accelerometer's energy."),
    ("Table 4 headers", "Its std columns are headed 1/8G, 1/4G, 1/2G but hold the 0.67, 0.48 and 0.21 g_rms runs; its "
                        "quiescent column repeats Table 3's."),
    ("Simulink mean", "A zero-bias model with 0.2 deg/√h white noise cannot give a 5 h mean of −0.045 deg/s: the "
                      "standard error of that mean is thousands of times smaller. The model chapter computes it and "
                      "works through the candidates."),
)


def arw_erratum(device: str, axis: str) -> str:
    """The key in :data:`ARW_ERRATA` of the erratum on the thesis's Table 2 ARW of ``device``'s ``axis``.

    Every ARW of Table 2 follows the garbled formula A2; the Epson's z value is, besides, a reading error.
    """
    return "epson_z" if device == "epson" and axis == "z" else "formula_a2"


def arw_note(device: str, axis: str, where: str) -> str:
    """The erratum on the thesis's Table 2 ARW of ``device``'s ``axis`` in words,
    for ``where`` ("chapter", "front_page").
    """
    return ARW_ERRATA[arw_erratum(device, axis)][where]


def table4_header_note(kind: str, stat: str, column: int) -> str:
    """The erratum on a published vibration column's header ("" when none): Table 4's std columns 0–2."""
    return TABLE4_HEADERS if kind == "random" and stat == "std" and column < 3 else ""
