"""Manufacturer datasheet values, read from small TOML files, in the conventions vendors write them.

A datasheet file holds what the manufacturer publishes for one IMU, and
nothing else. Every value that does not come from a cited source must be
listed in ``[assumptions]`` with the reasoning behind it, so that a report can
show which numbers are quoted and which are guesses.

Conventions
-----------
Datasheets state the same quantity in different ways; each has its own key,
and the loader converts to one internal form (ARW/VRW, and IEEE 952's bias
instability B), keeping what was written for the report (:attr:`Datasheet.as_written`):

* **white noise**: angle/velocity random walk (``arw_deg_rt_hr`` deg/√h,
  ``vrw_m_s_rt_hr`` m/s/√h) or the **noise density** of the rate
  (``noise_density_deg_s_rt_hz`` deg/s/√Hz, ``noise_density_mdps_rt_hz``
  mdps/√Hz, ``noise_density_ug_rt_hz`` µg/√Hz, ``noise_density_m_s2_rt_hz``).
  A one-sided density D in U/√Hz is the IEEE 952 N in U·√s, so ARW = 60·D.
* **bias**: IEEE Std 952's **bias instability B** (``bias_instability_deg_hr``,
  ``bias_instability_mg``, ...), or the **in-run bias stability** of Analog
  Devices, STMicroelectronics and Bosch (``in_run_bias_stability_deg_hr``,
  ``..._deg_s``, ``..._mg``, ``..._ug``), which is the Allan deviation's flat
  floor itself: floor = √(2 ln 2/π)·B = 0.6643·B, so B = floor / 0.6643.
  Typing an ADI/ST/Bosch number as B would make a consistent device look 1.5×
  better than its datasheet (and, the other way, 1.5× worse).

At most one key per quantity and sensor; two conventions for the same
quantity are an error (which one would be right?). The worked examples are in
``data/datasheets/README.md``.

Schema
------
::

    [device]                       # required
    name = "imu"                   # short id used in layouts and metrics
    model = "The IMU's make and model"
    source = "the datasheet, its revision and page"

    [gyro]                         # required: one white-noise key and one bias key
    arw_deg_rt_hr = 0.2            # or noise_density_deg_s_rt_hz / noise_density_mdps_rt_hz
    bias_instability_deg_hr = 6.0  # IEEE 952 B; or bias_instability_deg_s,
                                   # in_run_bias_stability_deg_hr / _deg_s (the Allan floor)
    range_deg_s = 150.0            # optional: measurement range (saturation), ±deg/s
    rrw_deg_hr_rt_hr = 1.0         # optional: rate random walk K, deg/h/√h (= 216000·K)
    resolution_deg_s = 0.005       # optional: LSB, deg/s
    natural_frequency_hz = 30.0    # optional: second-order sensor dynamics, Hz
    damping = 0.707                # optional: damping ratio of those dynamics (needs the frequency)

    [accel]                        # optional table, every key optional
    vrw_m_s_rt_hr = 0.04           # or noise_density_ug_rt_hz / noise_density_m_s2_rt_hz
    bias_instability_mg = 0.1      # IEEE 952 B; or bias_instability_ug / _m_s2,
                                   # in_run_bias_stability_mg / _ug (the Allan floor)
    range_g = 16.0                 # optional: measurement range, ±g
    resolution_mg = 0.5            # optional: LSB, mg

    [assumptions]                  # optional; one entry per value not taken from `source`
    "gyro.range_deg_s" = "why this value was chosen"

Unknown tables or keys raise :class:`~imuchar_helpers.errors.ImucharError`
naming the file, the key and the closest valid key, so a misspelling cannot
silently drop a value.

References
----------
IEEE Std 952-1997 Annex C, Table C.1 (B and the 0.6643 floor factor);
Analog Devices ADIS16405 data sheet, Rev. B ("in-run bias stability, 1σ",
the Allan floor); Bosch BMI088 data sheet (noise density in °/s/√Hz and µg/√Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from imuchar_helpers.errors import ImucharError
from imuchar_helpers.io.config import check_keys, load_toml
from imuchar_helpers.units import STANDARD_GRAVITY_M_S2

__all__ = ["Datasheet", "load_datasheet", "SCHEMA", "CONVENTIONS", "FLOOR_PER_B"]

#: The Allan floor of bias instability B is this × B (√(2 ln 2/π), IEEE 952 Table C.1).
FLOOR_PER_B = math.sqrt(2.0 * math.log(2.0) / math.pi)
_MG = STANDARD_GRAVITY_M_S2 * 1e-3

#: sensor -> quantity -> {key: (factor to the internal unit, convention as written)}.
#: Internal units: gyro ARW deg/√h, B deg/h; accel VRW m/s/√h, B mg.
CONVENTIONS: dict[str, dict[str, dict[str, tuple[float, str]]]] = {
    "gyro": {
        "white": {
            "arw_deg_rt_hr": (1.0, "angle random walk, deg/√h"),
            "noise_density_deg_s_rt_hz": (60.0, "rate noise density, deg/s/√Hz (ARW = 60·density)"),
            "noise_density_mdps_rt_hz": (0.06, "rate noise density, mdps/√Hz (ARW = 0.06·density)"),
        },
        "bias": {
            "bias_instability_deg_hr": (1.0, "bias instability B (IEEE 952), deg/h"),
            "bias_instability_deg_s": (3600.0, "bias instability B (IEEE 952), deg/s"),
            "in_run_bias_stability_deg_hr": (1.0 / FLOOR_PER_B, "in-run bias stability, deg/h: the Allan floor "
                                                                "(ADI/ST/Bosch), B = floor / 0.6643"),
            "in_run_bias_stability_deg_s": (3600.0 / FLOOR_PER_B, "in-run bias stability, deg/s: the Allan floor "
                                                                  "(ADI/ST/Bosch), B = floor / 0.6643"),
        },
    },
    "accel": {
        "white": {
            "vrw_m_s_rt_hr": (1.0, "velocity random walk, m/s/√h"),
            "noise_density_m_s2_rt_hz": (60.0, "acceleration noise density, m/s²/√Hz (VRW = 60·density)"),
            "noise_density_ug_rt_hz": (60.0 * 1e-6 * STANDARD_GRAVITY_M_S2, "acceleration noise density, µg/√Hz (VRW = "
                                                                            "60·density·9.80665e-6)"),
        },
        "bias": {
            "bias_instability_mg": (1.0, "bias instability B (IEEE 952), mg"),
            "bias_instability_ug": (1e-3, "bias instability B (IEEE 952), µg"),
            "bias_instability_m_s2": (1.0 / _MG, "bias instability B (IEEE 952), m/s²"),
            "in_run_bias_stability_mg": (1.0 / FLOOR_PER_B, "in-run bias stability, mg: the Allan floor "
                                                            "(ADI/ST/Bosch), B = floor / 0.6643"),
            "in_run_bias_stability_ug": (1e-3 / FLOOR_PER_B, "in-run bias stability, µg: the Allan floor "
                                                             "(ADI/ST/Bosch), B = floor / 0.6643"),
        },
    },
}
_OTHER_KEYS = {
    "gyro": ("range_deg_s", "rrw_deg_hr_rt_hr", "resolution_deg_s", "natural_frequency_hz", "damping"),
    "accel": ("range_g", "resolution_mg"),
}

# table -> {key: required?}; the one-of-each requirement of [gyro] is checked separately.
SCHEMA: dict[str, dict[str, bool]] = {
    "device": {"name": True, "model": True, "source": True},
    **{sensor: {key: False for group in CONVENTIONS[sensor].values() for key in group}
               | {k: False for k in _OTHER_KEYS[sensor]}
       for sensor in ("gyro", "accel")},
    "assumptions": {},  # free keys, each must name a value present in the file
}
_REQUIRED_TABLES = ("device", "gyro")
_REQUIRED_QUANTITIES = {"gyro": ("white", "bias")}
_STRING_KEYS = {"name", "model", "source"}
_POSITIVE_KEYS = {"range_deg_s", "resolution_deg_s", "natural_frequency_hz", "damping", "range_g", "resolution_mg"}
_QUANTITY_NAMES = {"white": "white noise (ARW/VRW or noise density)",
                   "bias": "bias (instability B or in-run stability)"}


@dataclass(frozen=True)
class Datasheet:
    """One IMU's published values, converted to one form. Optional values are ``None`` when absent.

    Attributes
    ----------
    name, model, source : str
        Short device id ("imu"), model description and citation of the values.
    gyro_arw_deg_rt_hr : float
        Gyro angle random walk, deg/√h (from whichever convention the file used).
    gyro_bias_instability_deg_hr : float
        Gyro bias instability B, deg/h (IEEE Std 952: Allan floor / 0.6643).
    gyro_range_deg_s : float or None
        Gyro measurement range, ±deg/s.
    gyro_rrw_deg_hr_rt_hr : float or None
        Gyro rate random walk K, deg/h/√h.
    gyro_resolution_deg_s : float or None
        Gyro output LSB, deg/s.
    gyro_natural_frequency_hz, gyro_damping : float or None
        Second-order sensor dynamics (natural frequency in Hz, damping ratio).
    accel_vrw_m_s_rt_hr : float or None
        Accelerometer velocity random walk, m/s/√h.
    accel_bias_instability_mg : float or None
        Accelerometer bias instability B, mg (IEEE 952).
    accel_range_g, accel_resolution_mg : float or None
        Accelerometer range (±g) and LSB (mg).
    as_written : tuple of (str, str)
        ``(internal field, "what the file said")`` for every converted value,
        e.g. ``("gyro_bias_instability_deg_hr", "in-run bias stability ... = 3 (B = 4.516 deg/h)")``.
    assumptions : tuple of (str, str)
        ``("table.key", reason)`` for every value that is an assumption, not a quote.
    path : str
        The file the values came from.
    """

    name: str
    model: str
    source: str
    gyro_arw_deg_rt_hr: float
    gyro_bias_instability_deg_hr: float
    gyro_range_deg_s: float | None = None
    gyro_rrw_deg_hr_rt_hr: float | None = None
    gyro_resolution_deg_s: float | None = None
    gyro_natural_frequency_hz: float | None = None
    gyro_damping: float | None = None
    accel_vrw_m_s_rt_hr: float | None = None
    accel_bias_instability_mg: float | None = None
    accel_range_g: float | None = None
    accel_resolution_mg: float | None = None
    as_written: tuple[tuple[str, str], ...] = field(default=())
    assumptions: tuple[tuple[str, str], ...] = field(default=())
    path: str = ""

    @property
    def accel_bias_instability_m_s2(self) -> float | None:
        """Accelerometer bias instability B, m/s²."""
        return None if self.accel_bias_instability_mg is None else self.accel_bias_instability_mg * _MG

    def is_assumption(self, key: str) -> bool:
        """Whether ``key`` (e.g. ``"gyro.range_deg_s"``) is labelled an assumption in the file."""
        return any(k == key for k, _ in self.assumptions)

    def written(self, field_name: str) -> str | None:
        """How the file stated the value behind ``field_name`` (None if absent)."""
        return next((text for name, text in self.as_written if name == field_name), None)

    def to_dict(self) -> dict:
        """Plain JSON-able dict of every field (``assumptions`` and ``as_written`` as dicts)."""
        out = {name: getattr(self, name) for name in (
            "name", "model", "source", "gyro_arw_deg_rt_hr", "gyro_bias_instability_deg_hr", "gyro_range_deg_s",
            "gyro_rrw_deg_hr_rt_hr", "gyro_resolution_deg_s", "gyro_natural_frequency_hz", "gyro_damping",
            "accel_vrw_m_s_rt_hr", "accel_bias_instability_mg", "accel_range_g", "accel_resolution_mg", "path")}
        out["as_written"] = dict(self.as_written)
        out["assumptions"] = dict(self.assumptions)
        return {k: (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v) for k, v in out.items()}


def _number(value, where: str) -> float:
    # bool is an int subclass in Python; "true" is never a valid physical value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ImucharError(f"{where} must be a number, got {value!r}; write it as a TOML float, e.g. 0.2")
    value = float(value)
    if not math.isfinite(value):
        raise ImucharError(f"{where} must be finite, got {value!r}; give the datasheet value or leave the key out")
    return value


_INTERNAL = {("gyro", "white"): "gyro_arw_deg_rt_hr", ("gyro", "bias"): "gyro_bias_instability_deg_hr",
             ("accel", "white"): "accel_vrw_m_s_rt_hr", ("accel", "bias"): "accel_bias_instability_mg"}
_INTERNAL_UNIT = {"gyro_arw_deg_rt_hr": "deg/√h", "gyro_bias_instability_deg_hr": "deg/h",
                  "accel_vrw_m_s_rt_hr": "m/s/√h", "accel_bias_instability_mg": "mg"}


def _convert(path: Path, sensor: str, values: dict) -> tuple[dict, list]:
    """The internal fields of one sensor's table, and how each was written."""
    out, written = {}, []
    for quantity, keys in CONVENTIONS[sensor].items():
        given = [key for key in keys if f"{sensor}.{key}" in values]
        if len(given) > 1:
            raise ImucharError(f"{path}: [{sensor}] gives {' and '.join(given)}, two conventions for the same "
                               f"{_QUANTITY_NAMES[quantity]}; keep the one the datasheet uses")
        if not given:
            if quantity in _REQUIRED_QUANTITIES.get(sensor, ()):
                raise ImucharError(f"{path}: [{sensor}] needs its {_QUANTITY_NAMES[quantity]}: add one of "
                                   f"{', '.join(keys)}")
            continue
        key = given[0]
        factor, text = keys[key]
        raw = values[f"{sensor}.{key}"]
        name = _INTERNAL[(sensor, quantity)]
        out[name] = raw * factor
        written.append((name, f"{key} = {raw:g} ({text}) → {out[name]:.4g} {_INTERNAL_UNIT[name]}"))
    return out, written


def _table_values(path: Path, table: str, content: dict) -> dict[str, object]:
    """``{"table.key": value}`` of one table: strings stripped, numbers checked for their sign."""
    values: dict[str, object] = {}
    for key, value in content.items():
        where = f"{path}: [{table}] {key}"
        if key in _STRING_KEYS:
            if not isinstance(value, str) or not value.strip():
                raise ImucharError(f"{where} must be a non-empty string, got {value!r}")
            values[f"{table}.{key}"] = value.strip()
            continue
        number = _number(value, where)
        if number < 0 or (key in _POSITIVE_KEYS and number == 0):
            sign = "positive" if key in _POSITIVE_KEYS else "zero or positive"
            raise ImucharError(f"{where} must be {sign}, got {number!r}")
        values[f"{table}.{key}"] = number
    return values


def load_datasheet(path) -> Datasheet:
    """Read one datasheet TOML file (schema and conventions in the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.toml`` file.

    Returns
    -------
    Datasheet
        Values converted to the fields' units; optional values absent from the
        file are ``None``.

    Raises
    ------
    ImucharError
        If the file is missing or not valid TOML, a required table or quantity
        is missing, a key is unknown (the message suggests the closest valid
        one), a quantity is given in two conventions, a value has the wrong
        type or sign, or an ``[assumptions]`` entry names a value the file does
        not contain.
    """
    path = Path(path)
    doc = load_toml(path, "datasheet")
    check_keys(doc, SCHEMA, source=path, where="the datasheet's top level")
    for table in _REQUIRED_TABLES:
        if table not in doc:
            raise ImucharError(f"{path}: missing table [{table}]; add it "
                               "(see data/datasheets/README.md for the schema)")

    values: dict[str, object] = {}
    for table, keys in SCHEMA.items():
        if table == "assumptions":
            continue
        content = doc.get(table, {})
        if not isinstance(content, dict):
            raise ImucharError(f"{path}: '{table}' must be a table written [{table}], not a value")
        check_keys(content, keys, source=path, where=f"[{table}]")
        values |= _table_values(path, table, content)
        for key, required in keys.items():
            if required and f"{table}.{key}" not in values:
                raise ImucharError(f"{path}: missing key '{key}' in [{table}]; it is required")

    if "gyro.damping" in values and "gyro.natural_frequency_hz" not in values:
        raise ImucharError(f"{path}: [gyro] damping given without natural_frequency_hz; add the frequency or drop the "
                           "damping")

    assumptions = doc.get("assumptions", {})
    if not isinstance(assumptions, dict):
        raise ImucharError(f"{path}: 'assumptions' must be a table written [assumptions]")
    check_keys(assumptions, values, source=path, where="[assumptions] (each key names a value of this file)")
    for key, reason in assumptions.items():
        if not isinstance(reason, str) or not reason.strip():
            raise ImucharError(f"{path}: [assumptions] '{key}' needs a reason string")

    converted, written = {}, []
    for sensor in ("gyro", "accel"):
        fields_, texts = _convert(path, sensor, values)
        converted |= fields_
        written += texts
    return Datasheet(
        name=values["device.name"],
        model=values["device.model"],
        source=values["device.source"],
        gyro_range_deg_s=values.get("gyro.range_deg_s"),
        gyro_rrw_deg_hr_rt_hr=values.get("gyro.rrw_deg_hr_rt_hr"),
        gyro_resolution_deg_s=values.get("gyro.resolution_deg_s"),
        gyro_natural_frequency_hz=values.get("gyro.natural_frequency_hz"),
        gyro_damping=values.get("gyro.damping"),
        accel_range_g=values.get("accel.range_g"),
        accel_resolution_mg=values.get("accel.resolution_mg"),
        as_written=tuple(written),
        assumptions=tuple((k, " ".join(v.split())) for k, v in assumptions.items()),
        path=str(path),
        **converted,
    )
