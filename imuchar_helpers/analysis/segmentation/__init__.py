"""Find vibration runs and quiescent stretches from the data, not from row numbers.

Hard-coded row ranges, a common way of cutting vibration files into runs,
fit one file only. Here the runs are found from the energy of the
accelerometer on the vibrated axis:

1. **Running RMS.** For every sample, the RMS about the local mean of the
   samples within ``±window_s/2`` (a running standard deviation on the real,
   jittered time axis). Removing the window mean rather than the record mean
   keeps slow drifts and DC shifts (a re-seated fixture, gravity leaking into
   the axis) from registering as excitation.
2. **Threshold from the quiet level.** The record is cut into blocks of
   ``min_duration_s`` (at least two windows); the quietest fifth of them (lowest median running
   RMS, at least one block) stand for the quiet state. With ``m`` their median
   running RMS and ``s = 1.4826·MAD`` its robust spread, the threshold is
   ``m + k_mad·s`` (default k_mad = 5), but at least ``1.2·m`` so that a
   quantized, nearly constant quiet signal does not put it at the noise floor.
3. **Runs.** Stretches above the threshold closer than ``merge_gap_s`` are
   joined (a sweep can dip through a notch of the sensor's response); those
   shorter than ``min_duration_s`` are not runs but *bursts* (start-up knocks).
4. **Edges.** Each run edge is refined to the sample where a two-variance
   Gaussian change-point model fits best within ±5 windows of the threshold
   crossing (maximum likelihood split; Hinkley 1970), instead of up to half a
   window early. On 20 Hz data with a run std 3× the quiet std, edges land
   within 0.75 s of the truth (median 0.2 s); at 2× the worst case is ~1.5 s,
   the statistical limit of so little contrast.
5. **Quiescent stretches.** Everything else, minus a guard band of
   ``guard_s`` on both sides of every run and burst (settling, ramps), in
   pieces of at least ``min_quiet_s``.

All steps work on time differences, so shifting ``time_s`` by a constant
shifts every boundary by the same amount.

References
----------
.. [1] D. V. Hinkley, "Inference about the change-point in a sequence of
   random variables", Biometrika 57(1), 1970, pp. 1-17.
.. [2] P. J. Rousseeuw and C. Croux, "Alternatives to the median absolute
   deviation", J. Am. Stat. Assoc. 88(424), 1993 (MAD scale factor 1.4826).
"""

from imuchar_helpers.analysis.segmentation.detection import find_segments, running_rms
from imuchar_helpers.analysis.segmentation.segments import (
    EXCITATION,
    QUIESCENT,
    Segment,
    SegmentationResult,
    Stitched,
    segment_mask,
    stitch,
)

__all__ = [
    "EXCITATION",
    "QUIESCENT",
    "Segment",
    "SegmentationResult",
    "Stitched",
    "find_segments",
    "running_rms",
    "segment_mask",
    "stitch",
]
