#!/usr/bin/env python3
"""Write small NetCDF fixtures with the C library (netCDF4-python, which bundles
libnetcdf and HDF5) and, next to them, the values as numpy computes them.

    pip install netCDF4 numpy
    python3 tests/data/make_netcdf_fixtures.py

The Rust tests (tests/netcdf_fixtures.rs) read each file with the pure-Rust reader
and compare with expected.json. The data are deterministic (no random numbers), so
running the script again gives the same values; the files themselves may differ in
HDF5 bookkeeping bytes between library versions.

Files:
  classic_current.nc   NetCDF-3 classic (CDF-1): uo/vo float32 (time, lat, lon),
                       time "hours since 2026-12-14 00:00:00", _FillValue on one node.
  packed_current.nc    NetCDF-4: uo/vo int16 with scale_factor, add_offset and
                       _FillValue (CF section 8.1), one filled node, one missing_value.
  forecast_current.nc  NetCDF-4 as ocean forecast services deliver it: unlimited
                       time, depth(1), latitude, longitude; float32 uo/vo with
                       standard_name eastward/northward_sea_water_velocity, chunked
                       (1, 1, 8, 8) over 13 x 13 (edge chunks partial), zlib
                       deflate level 4 with shuffle, _FillValue = 1e20 on two
                       land nodes.
"""
import json
import os

import netCDF4
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
T_UNITS = "hours since 2026-12-14 00:00:00"


def field(lat, lon, hours):
    """A smooth current (m/s): east and north components on (time, lat, lon)."""
    t = np.asarray(hours, dtype=np.float64)[:, None, None]
    la = np.asarray(lat, dtype=np.float64)[None, :, None]
    lo = np.asarray(lon, dtype=np.float64)[None, None, :]
    u = 0.3 + 0.2 * np.sin(8.0 * (lo - 5.0)) * np.cos(6.0 * (la - 60.0)) + 0.01 * t
    v = -0.1 + 0.15 * np.cos(5.0 * (lo - 5.0)) - 0.005 * t + 0.0 * la
    return u, v


def coords(nc, lat, lon, hours, lat_name="lat", lon_name="lon", unlimited=False):
    nc.createDimension("time", None if unlimited else len(hours))
    nc.createDimension(lat_name, len(lat))
    nc.createDimension(lon_name, len(lon))
    t = nc.createVariable("time", "f8", ("time",))
    t.standard_name = "time"
    t.units = T_UNITS
    t.calendar = "gregorian"
    t.axis = "T"
    t[:] = hours
    for name, sn, units, vals in [
        (lat_name, "latitude", "degrees_north", lat),
        (lon_name, "longitude", "degrees_east", lon),
    ]:
        c = nc.createVariable(name, "f8", (name,))
        c.standard_name = sn
        c.units = units
        c[:] = vals


def masked_list(a):
    """Row-major values with None where masked (JSON null)."""
    a = np.ma.asarray(a)
    flat = a.filled(np.nan).ravel()
    mask = np.ma.getmaskarray(a).ravel()
    return [None if m else float(x) for x, m in zip(flat, mask)]


def classic(expected):
    path = os.path.join(HERE, "classic_current.nc")
    lat = np.round(np.linspace(59.95, 60.05, 6), 6)
    lon = np.round(np.linspace(4.9, 5.1, 7), 6)
    hours = np.array([9.0, 10.0, 11.0, 12.0])
    u, v = field(lat, lon, hours)
    u32, v32 = u.astype(np.float32), v.astype(np.float32)
    fill = np.float32(-9999.0)
    u32[2, 3, 4] = fill
    with netCDF4.Dataset(path, "w", format="NETCDF3_CLASSIC") as nc:
        nc.Conventions = "CF-1.8"
        coords(nc, lat, lon, hours)
        for name, sn, data in [
            ("uo", "eastward_sea_water_velocity", u32),
            ("vo", "northward_sea_water_velocity", v32),
        ]:
            var = nc.createVariable(name, "f4", ("time", "lat", "lon"), fill_value=fill)
            var.standard_name = sn
            var.units = "m s-1"
            var.set_auto_mask(False)
            var[:] = data
    # What numpy makes of it, read back through the C library (masked, float32 → f64).
    with netCDF4.Dataset(path) as nc:
        expected["classic_current.nc"] = {
            "format": nc.data_model,
            "lat": nc["lat"][:].tolist(),
            "lon": nc["lon"][:].tolist(),
            "time": nc["time"][:].tolist(),
            "time_units": nc["time"].units,
            "uo": masked_list(nc["uo"][:]),
            "vo": masked_list(nc["vo"][:]),
            "masked_index": [2, 3, 4],
        }


def packed(expected):
    path = os.path.join(HERE, "packed_current.nc")
    lat = np.round(np.linspace(59.98, 60.02, 5), 6)
    lon = np.round(np.linspace(4.96, 5.04, 6), 6)
    hours = np.array([10.0, 11.0, 12.0])
    u, v = field(lat, lon, hours)
    fill = np.int16(-32767)
    missing = np.int16(-32000)
    info = {}
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        nc.Conventions = "CF-1.8"
        coords(nc, lat, lon, hours)
        for name, sn, data in [
            ("uo", "eastward_sea_water_velocity", u),
            ("vo", "northward_sea_water_velocity", v),
        ]:
            lo, hi = float(data.min()), float(data.max())
            scale = (hi - lo) / 60000.0
            offset = 0.5 * (hi + lo)
            raw = np.round((data - offset) / scale).astype(np.int16)
            if name == "uo":
                raw[1, 2, 3] = fill
                raw[2, 4, 5] = missing
            var = nc.createVariable(name, "i2", ("time", "lat", "lon"), fill_value=fill)
            var.standard_name = sn
            var.units = "m s-1"
            var.scale_factor = np.float64(scale)
            var.add_offset = np.float64(offset)
            var.missing_value = missing
            var.set_auto_maskandscale(False)
            var[:] = raw
            info[name] = {"scale_factor": scale, "add_offset": offset}
    # Unpacked by numpy independently of the C library's auto-scaling: raw · scale +
    # offset, with fill and missing_value masked; also the C library's own unpacking.
    with netCDF4.Dataset(path) as nc:
        entry = {"format": nc.data_model, "time": nc["time"][:].tolist()}
        for name in ["uo", "vo"]:
            var = nc[name]
            var.set_auto_maskandscale(False)
            raw = var[:].astype(np.float64)
            bad = (raw == float(fill)) | (raw == float(missing))
            unpacked = np.ma.masked_array(
                raw * info[name]["scale_factor"] + info[name]["add_offset"], mask=bad
            )
            var.set_auto_maskandscale(True)
            entry[name] = masked_list(unpacked)
            entry[name + "_c_library"] = masked_list(var[:])
            entry[name + "_scale_factor"] = info[name]["scale_factor"]
            # The unpacked value before packing, to check the quantum bound too.
            truth = np.ma.masked_array(u if name == "uo" else v, mask=bad)
            entry[name + "_true"] = masked_list(truth)
        entry["lat"] = nc["lat"][:].tolist()
        entry["lon"] = nc["lon"][:].tolist()
        entry["masked_index"] = [[1, 2, 3], [2, 4, 5]]
        expected["packed_current.nc"] = entry


def forecast(expected):
    path = os.path.join(HERE, "forecast_current.nc")
    lat = np.round(np.arange(59.90, 60.1001, 1.0 / 60.0), 6)  # 1 arc-minute
    lon = np.round(np.arange(4.80, 5.2001, 1.0 / 30.0), 6)
    hours = np.arange(0.0, 6.0, 1.0) + 8.0
    u, v = field(lat, lon, hours)
    fill = np.float32(1.0e20)
    land = (slice(None), 0, slice(0, 2))  # two "land" nodes in the south-west corner
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        nc.Conventions = "CF-1.8"
        nc.title = "spillsense test fixture shaped like an ocean forecast product"
        nc.createDimension("time", None)
        nc.createDimension("depth", 1)
        nc.createDimension("latitude", len(lat))
        nc.createDimension("longitude", len(lon))
        t = nc.createVariable("time", "f8", ("time",))
        t.standard_name = "time"
        t.units = T_UNITS
        t.calendar = "gregorian"
        t[:] = hours
        d = nc.createVariable("depth", "f4", ("depth",))
        d.standard_name = "depth"
        d.units = "m"
        d.positive = "down"
        d[:] = [0.494]
        for name, sn, units, vals in [
            ("latitude", "latitude", "degrees_north", lat),
            ("longitude", "longitude", "degrees_east", lon),
        ]:
            c = nc.createVariable(name, "f4", (name,))
            c.standard_name = sn
            c.units = units
            c[:] = vals
        for name, sn, data in [
            ("uo", "eastward_sea_water_velocity", u),
            ("vo", "northward_sea_water_velocity", v),
        ]:
            var = nc.createVariable(
                name,
                "f4",
                ("time", "depth", "latitude", "longitude"),
                zlib=True,
                complevel=4,
                shuffle=True,
                chunksizes=(1, 1, 8, 8),
                fill_value=fill,
            )
            var.standard_name = sn
            var.units = "m s-1"
            data = np.ma.masked_array(data[:, None, :, :].astype(np.float32))
            data[(slice(None), 0) + land[1:]] = np.ma.masked  # written as _FillValue
            var[:] = data
    with netCDF4.Dataset(path) as nc:
        uo = nc["uo"]
        filters = uo.filters()
        assert filters["zlib"] and filters["shuffle"], filters
        assert uo.chunking() == [1, 1, 8, 8], uo.chunking()
        expected["forecast_current.nc"] = {
            "format": nc.data_model,
            # float32 coordinates as the C library returns them (promoted to f64).
            "lat": nc["latitude"][:].astype(np.float64).tolist(),
            "lon": nc["longitude"][:].astype(np.float64).tolist(),
            "time": nc["time"][:].tolist(),
            "time_units": nc["time"].units,
            "uo": masked_list(nc["uo"][:, 0, :, :]),
            "vo": masked_list(nc["vo"][:, 0, :, :]),
            "chunking": uo.chunking(),
        }


def main():
    expected = {
        "generator": "tests/data/make_netcdf_fixtures.py",
        "netCDF4": netCDF4.__version__,
        "netcdf_c": netCDF4.__netcdf4libversion__,
        "hdf5": netCDF4.__hdf5libversion__,
        "numpy": np.__version__,
    }
    classic(expected)
    packed(expected)
    forecast(expected)
    with open(os.path.join(HERE, "expected.json"), "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")
    for name in sorted(os.listdir(HERE)):
        print(f"{name}: {os.path.getsize(os.path.join(HERE, name))} bytes")


if __name__ == "__main__":
    main()
