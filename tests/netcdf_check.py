"""Reads a `gyrofix replay --format netcdf` file back with xarray and compares every variable
with the CSV of the same replay, row by row (tests/netcdf.rs runs it).

    python3 tests/netcdf_check.py FILE.nc FILE.csv

The CSV has fixed decimals (headings 3 and 4, the correction 4, the uncertainty and the speed
error 3) and headings rounded within [0, 360); the NetCDF has the engine's doubles, so each is
compared within half the CSV's last digit, headings modulo 360, and the CSV's gyro column with
the gyro_index flag's meaning. Also checked: CF-1.8, units on every variable but the flags, the
flags' values and meanings (gyro_index's are the global attribute gyros), and the global
attributes naming the inputs and the configuration. Prints `ok: N rows` and exits 0, or one line per problem and
exits 1; a missing module is one line naming the pip package, exit 2.
"""

import csv
import math
import sys

try:
    import numpy as np
    import xarray as xr
    import scipy  # noqa: F401  (xarray's NetCDF-3 reader)
except ModuleNotFoundError as e:
    pip = {"numpy": "numpy", "xarray": "xarray", "scipy": "scipy"}.get(e.name, e.name)
    print(f"netcdf_check.py: Python module {e.name} missing: python3 -m pip install {pip}")
    sys.exit(2)

DECIMALS = {
    "gyro_heading": 3,
    "correction": 4,
    "corrected_heading": 4,
    "uncertainty": 3,
    "speed_error": 3,
}
HEADINGS = {"gyro_heading", "corrected_heading"}


def main(nc_path, csv_path):
    problems = []
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    raw = xr.open_dataset(nc_path, decode_times=False)
    ds = xr.open_dataset(nc_path)

    # Attributes.
    if ds.attrs.get("Conventions") != "CF-1.8":
        problems.append(f"Conventions is {ds.attrs.get('Conventions')!r}")
    for key in ("gyro_files", "attitude_files", "gyros", "config_file", "configuration"):
        if not str(ds.attrs.get(key, "")).strip():
            problems.append(f"global attribute {key} missing or empty")
    for name in ["time", *DECIMALS]:
        if not raw[name].attrs.get("units"):
            problems.append(f"{name} has no units")
    if raw["time"].attrs.get("standard_name") != "time":
        problems.append("time's standard_name is not time")
    for name in ("gyro_heading", "corrected_heading"):
        if raw[name].attrs.get("standard_name") != "platform_orientation":
            problems.append(f"{name}'s standard_name is not platform_orientation")
    meanings = str(ds["source"].attrs.get("flag_meanings", "")).split()
    values = [int(v) for v in np.atleast_1d(ds["source"].attrs.get("flag_values", []))]
    if meanings != ["gps", "estimator", "model", "none", "backup"] or values != [0, 1, 2, 3, 4]:
        problems.append(f"source flags: {values} {meanings}")
    gyros = str(ds.attrs.get("gyros", "")).split()
    gyro_meanings = str(ds["gyro_index"].attrs.get("flag_meanings", "")).split()
    gyro_values = [int(v) for v in np.atleast_1d(ds["gyro_index"].attrs.get("flag_values", []))]
    if gyro_meanings != gyros or gyro_values != list(range(len(gyros))):
        problems.append(f"gyro_index flags: {gyro_values} {gyro_meanings}, gyros {gyros}")

    # Rows.
    n = ds.sizes.get("time", 0)
    if n != len(rows):
        problems.append(f"{n} NetCDF rows against {len(rows)} CSV rows")
    secs = raw["time"].values
    times = ds["time"].values
    cols = {name: ds[name].values for name in DECIMALS}
    source = ds["source"].values
    gyro_index = ds["gyro_index"].values
    for i, row in enumerate(rows[: min(n, len(rows))]):
        want = np.datetime64(row["time"].rstrip("Z"), "us")
        got_us = round(float(secs[i]) * 1e6)
        want_us = int(want.astype("int64"))
        if got_us != want_us:
            problems.append(f"row {i}: time {secs[i]!r} s against {row['time']}")
        if abs(int((times[i] - want).astype("timedelta64[ns]").astype("int64"))) > 1000:
            problems.append(f"row {i}: decoded time {times[i]} against {row['time']}")
        for name, d in DECIMALS.items():
            text, v = row[name], float(cols[name][i])
            if text == "":
                if not math.isnan(v):
                    problems.append(f"row {i}: {name} {v} where the CSV has none")
                continue
            diff = v - float(text)
            if name in HEADINGS:
                diff = (diff + 180.0) % 360.0 - 180.0
            if not abs(diff) <= 0.5 * 10.0**-d + 1e-9:
                problems.append(f"row {i}: {name} {v!r} against {text}")
        if meanings and meanings[int(source[i])] != row["source"]:
            problems.append(f"row {i}: source {source[i]} against {row['source']}")
        if gyro_meanings and gyro_meanings[int(gyro_index[i])] != row["gyro"]:
            problems.append(f"row {i}: gyro_index {gyro_index[i]} against {row['gyro']}")
        if len(problems) > 20:
            break
    for p in problems[:20]:
        print(p)
    if problems:
        return 1
    print(f"ok: {len(rows)} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
