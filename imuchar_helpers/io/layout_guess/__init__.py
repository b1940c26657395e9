"""A starting layout guessed from a recording: ``make new-layout FILE=path/to/recording``.

Every format the readers take is guessed (:func:`guess`):

* **bags** (ROS 1 ``.bag``, a ROS 2 bag folder, ``.db3`` or ``.mcap``): the topics are listed
  with their types, counts and rates, and the layout reads the ``sensor_msgs/Imu`` topic
  (one device per topic when there are several, each with its ``topic``: one run each);
* **PX4 ULog**: its IMU topics and instances are listed; ``sensor_combined`` is read;
* **CSV, Parquet and LVM** tables: column names are matched against the usual spellings
  (``gx``, ``gyro_x``, ``wx``, ``angular_velocity_x``, ``omega_x``, ``ax``, ``acc_x``,
  ``accel_x``, ``linear_acceleration_x``, with or without unit suffixes such as ``_dps``,
  ``_rads``, ``_g``, ``_mps2``, and ``GyroX``-style or ``gyro_x [rad/s]`` spellings); one to
  three axes per sensor; columns without usable names are grouped in threes and told apart
  by their values. Units come from the suffix first and from the magnitudes second: an
  accelerometer at rest reads |g| ≈ 9.81 (m/s²), ≈ 1 (g) or ≈ 1000 (mg); a gyro's noise and
  bias must be plausible in the unit chosen (:func:`imuchar_helpers.units.gyro_unit_evidence`).

Every guess is written as one, with its evidence, beside the line it sets (``# GUESS: ...``),
and returned in :attr:`LayoutGuess.notes`. A table with no time column gets no rate: the
layout holds a commented ``sample_rate_hz`` line to fill in (or pass ``--rate``), because a
rate cannot be read from the numbers.

The package's parts: :mod:`~imuchar_helpers.io.layout_guess.names` (what a column's name says),
:mod:`~imuchar_helpers.io.layout_guess.evidence` (units from values), :mod:`~imuchar_helpers.io.layout_guess.table`
(a table's column map), :mod:`~imuchar_helpers.io.layout_guess.tables` and :mod:`~imuchar_helpers.io.layout_guess.logs`
(each format), :mod:`~imuchar_helpers.io.layout_guess.text` (the TOML lines) and
:mod:`~imuchar_helpers.io.layout_guess.entry` (:func:`guess` and the command line,
``python -m imuchar_helpers.io.layout_guess``).
"""

from imuchar_helpers.io.layout_guess.entry import guess, guess_layout, main, recording_format
from imuchar_helpers.io.layout_guess.text import LayoutGuess

__all__ = ["LayoutGuess", "guess", "guess_layout", "main", "recording_format"]
