"""Chapter options set in the manifest reach the chapters through `make report`'s build and are recorded."""

from __future__ import annotations

import json
import textwrap

import pytest

from imuchar_helpers.pipeline.execute import run_chapter

from conftest import write_simple_csv


@pytest.mark.notebook
def test_taus_octave_in_the_manifest_reaches_the_allan_chapter_and_its_metrics(tmp_path, simple_layout):
    write_simple_csv(tmp_path / "run.csv", n=12_400)  # 620 s at 20 Hz: just over the chapter's 10 min
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "opt"
        csv = "run.csv"
        layout = "{simple_layout.name}"
        kind = "static"
        chapters = ["02_allan_variance"]

        [runs.allan]
        taus = "octave"
        robust = true
    """))
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "opt", "02_allan_variance")
    metrics = json.loads((out / "opt" / "metrics" / "02_allan_variance.json").read_text())
    assert metrics["allan"]["taus"] == "octave" and metrics["allan"]["robust"] is True
    assert metrics["allan"]["sampling"] == "index", "an option the manifest leaves out keeps the notebook's default"
    executed = (out / "opt" / "02_allan_variance.ipynb").read_text()
    assert 'taus = \\"octave\\"' in executed, "papermill injected the manifest's value"


@pytest.mark.notebook
def test_robust_true_replaces_the_outliers_before_every_table_of_the_allan_chapter(tmp_path, simple_layout):
    import numpy as np
    import pandas as pd

    cols = write_simple_csv(tmp_path / "run.csv", n=12_400)
    frame = pd.read_csv(tmp_path / "run.csv")
    where = np.array([1_000, 4_321, 4_322, 9_000])  # three isolated outliers, one of them two samples long
    frame.loc[where, "gx"] += 0.01  # 50 robust σ of gx's noise
    frame.to_csv(tmp_path / "run.csv", index=False, float_format="%.12g")
    manifest = tmp_path / "runs.toml"
    manifest.write_text(textwrap.dedent(f"""
        [[runs]]
        id = "opt"
        csv = "run.csv"
        layout = "{simple_layout.name}"
        kind = "static"
        chapters = ["02_allan_variance"]

        [runs.allan]
        taus = "octave"
        robust = true
    """))
    out = tmp_path / "reports"
    assert run_chapter(manifest, out, "opt", "02_allan_variance")
    metrics = json.loads((out / "opt" / "metrics" / "02_allan_variance.json").read_text())
    outliers = metrics["allan"]["outliers"]
    assert outliers["replaced"] == where.size and outliers["threshold_sigma"] == 10.0
    assert metrics["devices"]["imu"]["gyro"]["x"]["spikes"] == where.size
    table = pd.read_csv(out / "opt" / "tables" / "02_allan_variance_outliers.csv")
    assert table["replaced"].sum() == where.size
    # the std check reads the cleaned series: gx's std is its noise's, not the outliers'
    check = pd.read_csv(out / "opt" / "tables" / "02_allan_variance_std_arw_check.csv")
    std = float(check.loc[check["axis"] == "x", "std [deg/s]"].iloc[0])
    assert std == pytest.approx(np.degrees(np.std(cols["gx"], ddof=1)), rel=0.02)
    assert f"{where.size:,} replaced" in (out / "opt" / "02_allan_variance.ipynb").read_text()
