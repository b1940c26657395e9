"""The thesis's part of chapter 2 (Allan variance): its Table 2 beside the published terms, and the replica's ARW."""

from __future__ import annotations

import pandas as pd

from imuchar_helpers.analysis.noise_terms import report_terms
from imuchar_helpers.thesis.errata import arw_note
from imuchar_helpers.thesis.published import DEVICES, published, replica_white_arw_deg_rt_hr


def thesis_table2(analyses: dict) -> pd.DataFrame:
    """The thesis's Table 2 beside the published gyro ARW and bias instability (and the slope method's), with notes.

    ``analyses`` is :func:`imuchar_helpers.chapters.allan.analyse_run`'s result.
    """
    table2 = published()["table2"]
    truth = replica_white_arw_deg_rt_hr()
    rows = []
    for device in DEVICES:
        analysis = analyses.get((device, "gyro"))
        if analysis is None:
            continue
        for i, axis in enumerate(analysis.axes):
            if axis not in ("x", "y", "z"):
                continue
            k = ("x", "y", "z").index(axis)
            report, slope = report_terms(analysis.selected[i]), report_terms(analysis.slope[i])
            rows.append({"device": device, "axis": axis,
                         "thesis ARW [deg/√h]": table2[device]["arw_deg_rt_hr"][k],
                         "ARW [deg/√h]": report["arw_deg_rt_hr"].value,
                         "slope ARW [deg/√h]": slope["arw_deg_rt_hr"].value,
                         "replica's own ARW [deg/√h]": truth.get(device),
                         "thesis BI [deg/h]": table2[device]["bias_instability_deg_hr"][k],
                         "BI [deg/h]": report["bias_instability_deg_hr"].value, "note": arw_note(device, axis,
                                                                                                 "chapter")})
    return pd.DataFrame(rows)


def thesis_arw_sentence(analyses: dict) -> str:
    """What the selected model gives for the replica's devices whose white noise the generator sets,
    against the slope method.
    """
    out = []
    for device, truth in replica_white_arw_deg_rt_hr().items():
        analysis = analyses.get((device, "gyro"))
        if analysis is None:
            continue
        model = [report_terms(t)["arw_deg_rt_hr"].value for t in analysis.selected]
        slope = [report_terms(t)["arw_deg_rt_hr"].value for t in analysis.slope]
        model = [v for v in model if v is not None]
        slope = [v for v in slope if v is not None]
        if not model:
            continue
        within = all(abs(v / truth - 1) < 0.05 for v in model)
        text = (f"**{device} white noise.** The replica gives the {device} a white rate noise of {truth:g} deg/√h, "
                "with white angle noise (an ADEV slope of −1) on top. The published model gives ARW "
                f"{min(model):.3g}–{max(model):.3g} deg/√h on its {len(model)} axes, "
                + ("the replica's own value within 5 %" if within else f"against the replica's {truth:g}"))
        if slope:
            text += (f"; the slope method reads {min(slope):.3g}–{max(slope):.3g}, because its −½ line goes through a "
                     f"point where the −1 term still adds to the curve")
        thesis = published()["table2"].get(device, {}).get("arw_deg_rt_hr")
        if thesis:
            text += f". The thesis's Table 2 gives {min(thesis):.3g}–{max(thesis):.3g} deg/√h for the {device}"
        out.append(text + ".")
    return "\n\n".join(out)
