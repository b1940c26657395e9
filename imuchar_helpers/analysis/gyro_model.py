"""A three-axis gyroscope simulator equivalent to Simulink's *Three-Axis Gyroscope*.

The reference is the Aerospace Blockset Three-Axis Gyroscope block [1]_
(measured rate = scale-factor/cross-coupling matrix × true rate + bias +
g-sensitive bias + white noise, through optional second-order dynamics and
saturation). A published reference may build a reduced version of it
(with a 16-bit saturation, say). To make every region of the Allan deviation appear
this model also adds the IEEE Std 952 [2]_ bias-instability and rate-random-walk
terms, and rounds the output to the LSB.

The chain, for an ``n×3`` true rate ``ω`` in deg/s sampled at ``fs``::

    u      = ω · Mᵀ                       (M: 3×3 scale factor & cross coupling)
    y      = H(u),  H(s) = ωn² / (s² + 2ζωn s + ωn²)    (per axis; optional)
    analog = y + b + G·a + c_T·(T − T_ref) + w + f + r + q + Σ gm + R·(t − T/2)
    out    = saturate(quantize(analog, LSB), ±range)

with ``b`` the constant bias, ``G`` the g-sensitivity (deg/s per m/s²) applied
to the specific force ``a``, ``c_T`` a temperature coefficient, and three noise
terms, each from :mod:`imuchar_helpers.analysis.noise`:

* ``w``: white rate noise of density N = ARW/60 deg/√s (σ(τ) = N/√τ);
* ``f``: flicker noise with B = BI/3600 deg/s (Allan floor 0.6643·B); the
  generator removes the record mean, so this term never shifts the mean;
* ``r``: rate random walk with K = RRW/216000 deg/s/√s (σ(τ) = K·√(τ/3));

and the rest of the Allan chapter's published model, so that a measured set is simulated with every term:

* ``q``: IEEE 952 angle quantization Q (deg), white angle noise differenced (σ²(τ) = 3Q²/τ²);
* ``gm``: first-order Gauss-Markov processes (σ deg/s, τc s), exact recursion, stationary from the start;
* a rate ramp R (deg/h²), deterministic and centred on the record's middle.

Discretisation of H(s)
----------------------
The default is the zero-order hold (``scipy.signal.cont2discrete``,
``method="zoh"``): it is exact when the true rate is held constant over each
sample interval, which is how a sampled rate drives a continuous block, so the
step response equals the continuous one at every sample; its poles are
``exp(p·T)``, so it is stable and has unit DC gain at any rate, including
20 Hz, where the Simulink-default ωn = 190 rad/s lies above Nyquist
(62.8 rad/s) and a prewarped bilinear map is undefined. Its price on sinusoids
is the hold's half-sample delay and ``sinc(f/fs)`` droop. ``"foh"`` (triangle
hold, exact for piecewise-linear input) has no delay and a ``sinc²(f/fs)``
droop, so it tracks sinusoids in phase; ``"bilinear"`` (Tustin, prewarped at
ωn) is offered for comparison. The tests check each of these statements.

Long records
------------
A stationary record longer than :data:`STREAM_ABOVE_SAMPLES` samples simulated
without its components (what the gyro-model chapter does at the run's own
length and rate) is made block by block (:data:`STREAM_BLOCK` rows) into a
memory-mapped scratch ``.npy`` (unlinked at once, so nothing is left behind:
its disk space goes with the last reference to the array), so the memory it
needs does not grow with the record. White noise and the rate random walk are
drawn from the same streams in the same order, so without flicker the record
is bit for bit the one the whole-array path gives; the flicker comes from
:class:`~imuchar_helpers.analysis.noise.FlickerStream` (Kasdin's filter,
approximated to about 1 % in Allan deviation, see there), its record mean
removed in a second pass over the file. Shorter records take the whole-array
path, unchanged.

Determinism
-----------
Every random term of every axis draws from its own stream,
``numpy.random.SeedSequence(seed, spawn_key=(term, axis))`` (the same streams
``SeedSequence(seed).spawn`` would give), so one seed reproduces a run exactly
and switching a term or an axis off leaves every other component unchanged.

Layout
------
This module is the public home of the simulator; its parts live by role in
:mod:`~imuchar_helpers.analysis.gyro_effects` (quantization, saturation,
dynamics), :mod:`~imuchar_helpers.analysis.gyro_params` (:class:`GyroParams`
and the unit factors), :mod:`~imuchar_helpers.analysis.gyro_terms` (the
seeded random and published terms), :mod:`~imuchar_helpers.analysis.gyro_simulation`
(:class:`GyroModel`, :class:`SimulatedGyro`) and
:mod:`~imuchar_helpers.analysis.gyro_demo` (:func:`response_demo`), each
importing only those before it; every name is re-exported here.

References
----------
.. [1] MathWorks, Aerospace Blockset, "Three-axis Gyroscope" block reference
   (after R. M. Rogers, *Applied Mathematics in Integrated Navigation
   Systems*, AIAA, 2000).
.. [2] IEEE Std 952-1997, Annex C, eq. (C.2) and Table C.1.
.. [3] N. J. Kasdin and T. Walter, "Discrete simulation of power law noise",
   Proc. IEEE Frequency Control Symposium, 1992.
"""

from __future__ import annotations

# re-exports: the public names below, and the streamed path's two constants
from imuchar_helpers.analysis.gyro_demo import ResponseDemo, response_demo
from imuchar_helpers.analysis.gyro_effects import discretize_dynamics, dynamics_transfer_function, quantize, saturate
from imuchar_helpers.analysis.gyro_params import (
    ARW_PER_N,
    BI_PER_B,
    RRW_PER_K,
    SIMULINK_DAMPING,
    SIMULINK_NATURAL_FREQUENCY_HZ,
    GyroParams,
)
from imuchar_helpers.analysis.gyro_simulation import (
    STREAM_ABOVE_SAMPLES,  # noqa: F401
    STREAM_BLOCK,  # noqa: F401
    GyroModel,
    SimulatedGyro,
    sample_count,
)

__all__ = [
    "ARW_PER_N",
    "BI_PER_B",
    "RRW_PER_K",
    "SIMULINK_NATURAL_FREQUENCY_HZ",
    "SIMULINK_DAMPING",
    "GyroParams",
    "GyroModel",
    "SimulatedGyro",
    "ResponseDemo",
    "quantize",
    "saturate",
    "discretize_dynamics",
    "dynamics_transfer_function",
    "response_demo",
    "sample_count",
]
