"""The thesis's part of chapter 2: its Table 2 beside the published terms, and the replica's own white noise."""

from __future__ import annotations

import pytest

from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.chapters import allan as ar
from imuchar_helpers.io.layout import load_layout
from imuchar_helpers.io.reading import read_run
from imuchar_helpers.thesis.allan import thesis_arw_sentence, thesis_table2
from imuchar_helpers.thesis.published import replica_white_arw_deg_rt_hr
from imuchar_helpers.thesis.replica import SBG_DATASHEET_ARW_DEG_RT_HR

from conftest import ROOT


@pytest.mark.slow
def test_replica_sbg_white_noise_is_the_replicas_own():
    """The replica SBG: white rate noise 0.16 deg/√h under white angle noise; the published ARW is 0.16, not the
    slope's 0.24.
    """
    WHITE_ARW_DEG_RT_HR = replica_white_arw_deg_rt_hr()
    assert WHITE_ARW_DEG_RT_HR["sbg"] == SBG_DATASHEET_ARW_DEG_RT_HR  # the generator and the report agree on the truth

    path = ROOT / "data/replica/static.csv"
    if not path.is_file():
        pytest.skip("run `make data` first")
    data = read_run(path, load_layout(ROOT / "data/layouts/testbed36.toml"), devices=("sbg",))
    sbg = ar.analyse_sensor(data.time_s, data.values("sbg", "gyro"), device="sbg", sensor="gyro")
    analyses = {("sbg", "gyro"): sbg}
    for i in range(3):
        assert report_terms(sbg.selected[i])["arw_deg_rt_hr"].value == pytest.approx(WHITE_ARW_DEG_RT_HR["sbg"],
                                                                                     rel=0.05)
        assert report_terms(sbg.slope[i])["arw_deg_rt_hr"].value > 1.3 * WHITE_ARW_DEG_RT_HR["sbg"]
    text = thesis_arw_sentence(analyses)
    assert "the replica's own value within 5 %" in text and "Table 2" in text
    table = thesis_table2(analyses)
    assert list(table["axis"]) == ["x", "y", "z"] and set(table["device"]) == {"sbg"}
    assert table["note"].str.contains("formula A2").all(), "the SBG's axes carry the formula erratum only"
