"""The thesis's text in the chapters: per chapter, the Markdown shown above each of its thesis-only parts.

A notebook writes ``if ctx.plugin_part("thesis", key):`` above a thesis-only part; on a run with ``thesis = true``
that shows ``NOTES[chapter][key]`` (nothing when there is no such text) and runs the part, on any other run
neither (:meth:`imuchar_helpers.chapters.context.ChapterContext.plugin_part`).
"""

from __future__ import annotations

#: The banner's SYNTHETIC label on the replica's runs.
SYNTHETIC_NOTE = (
    "**SYNTHETIC DATA.** This run is the project's seeded replica of the thesis testbed "
    "recordings, calibrated to the thesis's published tables and datasheet noise terms. "
    "It is not a measurement; it exercises the method on data shaped like the thesis's."
)

#: Chapter 2's notes: the std check's (above its table) and the Table 2 comparison's.
_ALLAN_STD = (
    "The thesis's Table 1 std of 0.012 deg/s (Epson) and 0.0486 deg/s (SBG) imply about 0.16 and 0.65 deg/√h, "
    "against the 0.071 and 0.33 of its Table 2; it never compared them."
)

_ALLAN_COMPARISON = (
    "For the thesis's replica, its published Table 2 stands beside the recomputed values. The replica is SYNTHETIC "
    "and its noise is a documented reconstruction: bias instability at the datasheet values (6 and 8 deg/h) as "
    "flicker noise; for the Epson, white rate noise scaled to Table 1's std, so its Allan ARW follows the "
    "std-implied value of the check above; for the SBG, its datasheet ARW of 0.16 deg/√h plus white angle noise "
    "(an ADEV slope of −1) filling Table 1's std. The recomputed values therefore test the method, not the "
    "thesis's IMUs. Where they differ from Table 2, the thesis's own numbers explain why:\n\n"
    '- **Formula A2** of the thesis, "ARW = √(τ·60)", is garbled. N is the value of the −½ line at τ = 1 s; with '
    "rates in deg/s it is in deg/√s, and the ARW in deg/√h is 60·N.\n"
    "- **The Epson z ARW of 0.8686 deg/√h** is about ten times its x and y values while its standard deviation "
    "matches theirs: almost certainly a misreading of the plot.\n"
    "- **The std check above** shows the thesis's Table 2 ARW values are too low for its own Table 1 std, by about "
    "a factor of two."
)

_VIBRATION_COMMON = {
    "timing": "The thesis testbed polled three IMUs in one loop; its steps were not a clean 50 ms.",
    "truth": "For the SYNTHETIC replica of the thesis's runs the generator's true run boundaries are known, which "
             "tests the segmentation itself:",
    "constant_dt": (
        "### The thesis's constant step\n\n"
        "The thesis removed each test's mean from the rate, multiplied by a constant 0.05 s and summed. The figure "
        "puts that constant-0.05 s version (dashed, on its own assumed time axis) beside the real-step one for the "
        "shaken axis; the table gives, per test and device, the largest gap between the two, the error in the duration "
        "the constant step assumes, and the final value on the real steps (the other axes are in the chapter's "
        "`constant_dt_error` table). Removing each test's own mean forces the constant-dt sum to end at zero whatever "
        "the data, which is why the table above also integrates with the **quiescent** mean removed."
    ),
}

#: Thesis-only text of each chapter, by key (Markdown); shown by ``ChapterContext.plugin_part``.
NOTES: dict[str, dict[str, str]] = {
    "01_static_bias": {
        "overview": ("This run is the thesis's (Young 2015). The thesis (section 4.1, Table 1) reports the bias and "
                     "standard deviation of a 5 h record of the Epson and the SBG Ellipse; its figures 22–25 are this "
                     "chapter's raw and debiased plots."),
        "timing": "The thesis testbed polled three IMUs in one loop, so its steps were not a clean 50 ms.",
        "table1": (
            "## Compared with the thesis\n\n"
            "The published Table 1 stands beside this run's values. The replica is SYNTHETIC and was calibrated to "
            "Table 1, so agreement here checks the pipeline (reading, unit conversion from rad/s and g, statistics), "
            "not the IMUs."
        ),
    },
    "02_allan_variance": {
        "std_check": _ALLAN_STD,
        "table2": "## Compared with the thesis\n\n" + _ALLAN_COMPARISON,
    },
    "03_sine_sweep": {
        **_VIBRATION_COMMON,
        "overview": (
            "This run is the thesis's (Young 2015, chapter 6): the Epson and SBG Ellipse IMUs on a vibration table for "
            "three constant-amplitude sine sweeps from 2 Hz to 2 kHz, 408 s each, at 1/8, 1/4 and 1/2 g_rms along the "
            "IMU x axis. The thesis cut the runs with row ranges typed into its MATLAB code, integrated on an assumed "
            "constant 0.05 s step and drew its spectra from unscaled `fft` magnitudes; the sections below compare "
            "those choices with the data. This chapter's figures correspond to the thesis's Fig. 39–45 and its "
            "Appendix C1–C2 and C5–C6; its mean-and-std table to Table 3."
        ),
        "row_ranges": (
            "### The thesis's row ranges on this file\n\n"
            "The sine row ranges the thesis hard-coded (recorded under `[testbed]` in "
            "`imuchar_helpers/data/thesis_published.toml`) laid on this file's time axis and compared with the runs "
            "the data shows."
        ),
        "spectra": (
            "The thesis drew its IMU spectra (Figs. 43–45) from raw `fft` magnitudes, which have no unit and change "
            "with the record length. Its sweep ran from 2 Hz to 2 kHz: all but its lowest octaves lie above the ~10 Hz "
            "Nyquist frequency of the ~20 Hz logs. The spectra in its Fig. 37 and Appendix B (sine sweep) are the "
            "**vibration table's own control spectra**, measured by the table's accelerometer at its rate; they are "
            "not IMU data, and nothing in the IMU logs can reproduce them."
        ),
        "comparison": (
            "## Compared with the thesis\n\n"
            "The published Table 3 stands beside this run's gyro means and stds. The replica is **SYNTHETIC**: it was "
            "calibrated to Table 3, run by run and for the quiescent stitch, so agreement here checks the pipeline "
            "(reading, rad/s to deg/s, segmentation, stitching, statistics), not the IMUs."
        ),
        "conclusions": (
            "The thesis's conclusions from this test rest on its std table alone: that the SBG is about four times "
            "noisier than the Epson, and that vibration changes little. This run's ratio between the devices is in the "
            "mean-and-std section; whether vibration changes the bias or the noise is answered, with an uncertainty, "
            "in the sensitivity section. The thesis's spectra (Figs. 43–45) cannot be compared: they were unscaled "
            "`fft` magnitudes of ~20 Hz data, and its shaker spectra (Fig. 37 and Appendix B (sine sweep)) are not IMU "
            "data."
        ),
    },
    "04_random_vibration": {
        **_VIBRATION_COMMON,
        "overview": (
            "This run is the thesis's (Young 2015, chapter 7): the Epson and SBG Ellipse IMUs on a vibration table for "
            "three broadband random runs of 300 s each, at 0.67, 0.48 and 0.21 g_rms along the IMU x axis. The thesis "
            "cut the runs with row ranges typed into its MATLAB code, integrated on an assumed constant 0.05 s step "
            "and drew its spectra from unscaled `fft` magnitudes; the sections below compare those choices with the "
            "data. This chapter's figures correspond to the thesis's Fig. 46–51 and its Appendix C3–C4 and C7–C8; its "
            "mean-and-std table to Table 4. The thesis does not state the random test's band; the chapter's "
            "parameters assume 20 Hz–2 kHz, the usual range of random vibration specifications."
        ),
        "row_ranges": (
            "### The thesis's row ranges on this file\n\n"
            "The random row ranges the thesis hard-coded (recorded under `[testbed]` in "
            "`imuchar_helpers/data/thesis_published.toml`) laid on this file's time axis and compared with the runs "
            "the data shows."
        ),
        "spectra": (
            "The thesis drew its IMU spectra (Figs. 49–51) from raw `fft` magnitudes, which have no unit and change "
            "with the record length. Whatever its random band was, it lies almost entirely above the ~10 Hz Nyquist "
            "frequency of the ~20 Hz logs. The spectra in its Fig. 38 and Appendix B (random test) are the **vibration "
            "table's own control spectra**, measured by the table's accelerometer at its rate; they are not IMU data, "
            "and nothing in the IMU logs can reproduce them."
        ),
        "comparison": (
            "## Compared with the thesis\n\n"
            "The published Table 4 stands beside this run's gyro means and stds. The replica is **SYNTHETIC**: it was "
            "calibrated to Table 4, run by run and for the quiescent stitch, so agreement here checks the pipeline "
            "(reading, rad/s to deg/s, segmentation, stitching, statistics), not the IMUs."
        ),
        "errata": (
            "**Table 4's headers are wrong in the thesis.** Its std table is headed \"1/8G 1/4G 1/2G\", the sine "
            "sweep's levels, and its mean table \".067G .48G .215G\"; the columns are the 0.67, 0.48 and 0.21 g_rms "
            "random runs. Its quiescent column also repeats Table 3's exactly, although the random file has its own "
            "quiet stretches; the check below compares the two published columns. The comparison above reads the "
            "published columns in their printed order, as the runs they hold."
        ),
        "conclusions": (
            "The thesis's conclusions from this test rest on its std table alone: that the SBG is about four times "
            "noisier than the Epson, and that vibration changes little. This run's ratio between the devices is in the "
            "mean-and-std section; whether vibration changes the bias or the noise is answered, with an uncertainty, "
            "in the sensitivity section. The thesis's spectra (Figs. 49–51) cannot be compared: they were unscaled "
            "`fft` magnitudes of ~20 Hz data, and its shaker spectra (Fig. 38 and Appendix B (random test)) are not "
            "IMU data."
        ),
    },
    "05_gyro_model": {
        "overview": (
            "This run is the thesis's (Young 2015). The thesis (section 4.4) built a gyro model in Simulink: white "
            "rate noise into a sensitivity gain, a dynamics block and a saturation. It ran it still for 5 h with an "
            "angle random walk of 0.2 deg/√h and a gain of 0.125, reported a mean of −0.045 deg/s and showed the Allan "
            "plot of the result (Fig. 30 and 31). The first section below redoes that run and tests its mean; the rest "
            "of the chapter is the same for every run."
        ),
        "simulink": (
            "## The thesis's Simulink run, redone (Fig. 30 and 31)\n\n"
            "The thesis gives the ARW (0.2 deg/√h, the Epson datasheet value), the gain (0.125), a zero bias, a "
            "dynamics block and a 16-bit saturation, and a 5 h stationary run. It does not give the transfer function, "
            "where the gain acts, the range behind \"16 bits\" or the sampling rate. The assumptions made to fill "
            "those gaps are listed under the figure; with the table still, none of them changes the noise. The run "
            "below is the model as described, at 20 Hz (the rate of the thesis's recordings)."
        ),
        "mean": (
            "### Why the thesis's mean cannot come from its model\n\n"
            "A model with zero bias and white noise only has a record mean that is itself a zero-mean random number, "
            "with a standard error of N/√T for a density N and a length T. The table tests that, and a list of other "
            "mechanisms that could shift a mean, each at the level the thesis states or implies: the standard error "
            "(random mechanisms) or the offset (fixed ones), how far the reported mean lies from zero in those units, "
            "and the level each mechanism would need to produce it. The first row follows from the model as the thesis "
            "describes it and is not in doubt. Every row marked *inference* is a guess at what the unpublished diagram "
            "might have contained: the arithmetic says which guesses are *able* to give −0.045 deg/s, not which one "
            "did."
        ),
        "table2": (
            "## Compared with the thesis and the datasheets\n\n"
            "The thesis's Table 2 (its Allan values per axis and the datasheet values) beside the terms this run's "
            "measured model uses. The replica is SYNTHETIC: its noise was built from the datasheet terms and scaled to "
            "the thesis's Table 1 standard deviations, so agreement with the datasheet checks the pipeline, not the "
            "IMUs. The thesis's own Allan values are discussed in the Allan chapter."
        ),
    },
}


def note(chapter: str, key: str) -> str:
    """The thesis-only text ``key`` of ``chapter`` ("" when the chapter has none by that key)."""
    return NOTES.get(chapter, {}).get(key, "")
