"""Chapter options in the manifest: [runs.allan], [runs.vibration], [runs.model] are checked like every key."""

from __future__ import annotations

import pytest

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.chapter_options import TABLES, chapter_parameters
from imuchar_helpers.io.manifest import load_manifest, notebook_of

STATIC = 'id = "a"\ncsv = "a.csv"\nlayout = "l.toml"\nkind = "static"\n'
SINE = 'id = "v"\ncsv = "v.csv"\nlayout = "l.toml"\nkind = "sine"\n'


def _manifest(tmp_path, run: str, tables: str):
    path = tmp_path / "runs.toml"
    path.write_text(f"[[runs]]\n{run}{tables}")
    return path


def test_options_are_read_validated_and_passed_to_their_chapters_only(tmp_path):
    path = _manifest(tmp_path, STATIC, '[runs.allan]\ntaus = "octave"\nrobust = true\nsampling = "resample"\n'
                                        '[runs.model]\nseed = 7\ndevices = ["imu", "ref"]\nduration_s = 3600\n')
    (run,) = load_manifest(path)
    assert run.options == {"allan": {"taus": "octave", "robust": True, "sampling": "resample"},
                           "model": {"seed": 7, "devices": "imu,ref", "duration_s": 3600.0}}
    assert chapter_parameters(run.options, "02_allan_variance") == {"taus": "octave", "robust": True,
                                                                    "sampling": "resample"}
    assert chapter_parameters(run.options, "05_gyro_model") == {"seed": 7, "devices": "imu,ref", "duration_s": 3600.0}
    assert chapter_parameters(run.options, "01_static_bias") == {}


def test_filter_rate_reaches_the_allan_chapter(tmp_path):
    (run,) = load_manifest(_manifest(tmp_path, STATIC, "[runs.allan]\nfilter_rate_hz = 200\n"))
    assert chapter_parameters(run.options, "02_allan_variance") == {"filter_rate_hz": 200.0}


def test_a_tau_list_and_no_options_at_all(tmp_path):
    (run,) = load_manifest(_manifest(tmp_path, STATIC, "[runs.allan]\ntaus = [0.1, 1, 10.5]\n"))
    assert run.options["allan"]["taus"] == [0.1, 1.0, 10.5]
    (plain,) = load_manifest(_manifest(tmp_path, STATIC, ""))
    assert plain.options == {}


@pytest.mark.parametrize(
    "run, tables, pattern",
    [
        (STATIC, "[runs.allan]\ntau = 'octave'\n", r"unknown key 'tau' in \[runs\.allan\] of run 'a'; did you mean "
                                                   r"'taus'\?"),
        (STATIC, "[runs.allen]\ntaus = 'octave'\n", r"unknown key 'allen' in run 1 .*; did you mean 'allan'\?"),
        (STATIC, "[runs.allan]\ntaus = 'weekly'\n", r"\[runs\.allan\] taus = 'weekly' in run 'a'; it takes \"octave\", "
                                                    r"\"decade\", \"dense\""),
        (STATIC, "[runs.allan]\ntaus = [1, 0.5]\n", r"taus = \[1, 0\.5\] .* an increasing list"),
        (STATIC, "[runs.allan]\nrobust = 'yes'\n", r"robust = 'yes' in run 'a'; it takes true or false"),
        (STATIC, "[runs.allan]\nsampling = 'spline'\n", r"sampling = 'spline' .* \"index\" or \"resample\""),
        (STATIC, "[runs.allan]\nfilter_rate_hz = -200\n",
         r"filter_rate_hz = -200 in run 'a'; it takes a rate in Hz ≥ 0"),
        (STATIC, "[runs.allan]\nfilter_rate_hz = '200 Hz'\n", r"filter_rate_hz = '200 Hz' .* a rate in Hz"),
        (STATIC, "[runs.model]\nestimater = 'fit'\n", r"did you mean 'estimator'\?"),
        (STATIC, "[runs.model]\nseed = -1\n", r"seed = -1 .* an integer ≥ 0"),
        (STATIC, "[runs.model]\nseed = 1.5\n", r"seed = 1\.5"),
        (STATIC, "[runs.vibration]\nguard_s = 5\n", r"has a \[runs\.vibration\] table, but its kind builds "
                                                    r"01_static_bias, .* not 03_sine_sweep or 04_random_vibration"),
        (SINE, "[runs.vibration]\nguard = 5\n", r"did you mean 'guard_s'\?"),
        (SINE, "[runs.vibration]\nrunning_std_window = 1\n", r"running_std_window = 1 .* an integer ≥ 2"),
        (SINE, "[runs.vibration]\nexcitation_low_hz = 200.0\nexcitation_high_hz = 20.0\n", r"excitation_low_hz 200 ≥ "
                                                                                           r"excitation_high_hz 20"),
        (SINE, "[runs.vibration]\nmin_run_s = 0\n", r"min_run_s = 0 .* a positive number"),
        (SINE, "[runs.model]\nseed = 1\n", r"kind builds 03_sine_sweep, not 05_gyro_model"),
        (SINE, "vibration = 3\n", r"'vibration' in run 'v' must be a table"),
    ],
)
def test_bad_options_are_one_clear_line(tmp_path, run, tables, pattern):
    path = _manifest(tmp_path, run, tables)
    with pytest.raises(ImucharError, match=pattern) as info:
        load_manifest(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_every_option_is_a_parameter_of_its_notebooks_with_the_same_default():
    import nbformat

    from conftest import ROOT

    for table, (chapters, options) in TABLES.items():
        for chapter in chapters:
            nb = nbformat.read(ROOT / "notebooks" / f"{notebook_of(chapter)}.ipynb", as_version=4)
            source = next(c.source for c in nb.cells if "parameters" in c.metadata.get("tags", []))
            for key, option in options.items():
                assert f"\n{key}: " in source, (chapter, key)
                if option.default is not None:
                    line = next(line for line in source.splitlines() if line.startswith(f"{key}: "))
                    assert line.split(" = ", 1)[1].split("  #")[0] == repr(option.default).replace("'", '"'), \
                        (chapter, key, line)
