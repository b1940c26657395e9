"""Test and benchmark helpers that need no pytest: the layouts of the small synthetic CSV runs.

``tests/conftest.py`` re-exports them for the tests; ``bench/bench_scale.py`` imports them too,
so every synthetic run is described by the same layout text.
"""

from __future__ import annotations


def imu_layout(*, name: str | None = None, description: str | None = None, time_column: str | None = "t_ms",
               time_unit: str = "ms", sample_rate_hz: float | None = None, device: str = "imu",
               gyro_unit: str = "rad/s", accel_unit: str = "g") -> str:
    """The TOML of a layout for a CSV with a header, a time column and one device's ``gx gy gz`` and ``ax ay az``.

    Parameters
    ----------
    time_column : str or None
        The time column's name; None for a table without one (then give ``sample_rate_hz``).
    sample_rate_hz : float, optional
        ``[layout] sample_rate_hz``: the rate the layout states (it overrides the time column's).
    """
    meta = [f'name = "{name}"'] if name else []
    meta += [f'description = "{description}"'] if description else []
    meta += ["header = true"] + ([f"sample_rate_hz = {sample_rate_hz!r}"] if sample_rate_hz is not None else [])
    time = f'[time]\ncolumn = "{time_column}"\nunit = "{time_unit}"\n\n' if time_column is not None else ""
    return "[layout]\n" + "\n".join(meta) + "\n\n" + time + sensors_toml(device, gyro_unit=gyro_unit,
                                                                         accel_unit=accel_unit)


def sensors_toml(device: str, *, gyro_columns=("gx", "gy", "gz"), gyro_unit: str = "rad/s", accel_columns=("ax", "ay",
                                                                                                           "az"),
                 accel_unit: str = "g") -> str:
    """A layout's ``[devices.<device>.gyro]`` and ``[devices.<device>.accel]`` tables (columns: names or field
    paths).
    """
    def table(sensor: str, columns, unit: str) -> str:
        listed = ", ".join(f'"{c}"' for c in columns)
        return f'[devices.{device}.{sensor}]\ncolumns = [{listed}]\nunit = "{unit}"\n'

    return table("gyro", gyro_columns, gyro_unit) + "\n" + table("accel", accel_columns, accel_unit)


#: The layout of the real ADIS16405 records in ``../shared/data/adis16405_replicates`` (see its README).
ADIS16405_LAYOUT = """[layout]
name = "adis16405"
header = true
comment = "#"

[time]
column = "t_s"
unit = "s"

[devices.adis.gyro]
columns = ["gyro_x_dps", "gyro_y_dps", "gyro_z_dps"]
unit = "deg/s"

[devices.adis.accel]
columns = ["acc_x_g", "acc_y_g", "acc_z_g"]
unit = "g"
"""
