"""Labelled results: every result type's ``to_xarray()`` survives a netCDF round trip, carries
units and long names, and holds the same numbers as the result object itself (and its JSON
shape); the one JSON sanitiser; the atomic netCDF writer."""

from __future__ import annotations

import math

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

from beamgyro import Device, rotating, statics  # noqa: E402
from beamgyro._core import serialize as results  # noqa: E402
from beamgyro.rom.reduced import ReducedOrderModel  # noqa: E402
from beamgyro.structure import modes  # noqa: E402


@pytest.fixture(scope="module")
def dev():
    return Device.thesis()


@pytest.fixture(scope="module")
def rom(dev):
    return ReducedOrderModel.from_device(dev)


def roundtrip(obj, tmp_path, name="r.nc"):
    """``obj.to_xarray()`` written with :func:`results.write_netcdf` and read back."""
    ds = obj.to_xarray()
    assert isinstance(ds, xr.Dataset)
    path = results.write_netcdf(obj, tmp_path / name)
    with xr.open_dataset(path) as back:
        back = back.load()
    assert set(back.variables) == set(ds.variables)
    for k in ds.variables:
        a, b = ds[k].values, back[k].values
        assert a.shape == b.shape, k
        if a.dtype.kind in "fc":
            np.testing.assert_allclose(b, a, rtol=0, atol=0, equal_nan=True, err_msg=k)
        else:
            assert a.tolist() == b.tolist(), k
        # every variable and coordinate carries units and a long name, also after reading back
        assert "units" in back[k].attrs and back[k].attrs["long_name"], k
        assert back[k].attrs["units"] == ds[k].attrs["units"], k
    assert back.attrs.keys() == ds.attrs.keys()
    for key, value in ds.attrs.items():
        assert isinstance(value, str | int | float | np.ndarray), (key, type(value))
        assert np.array_equal(np.asarray(back.attrs[key]), np.asarray(value)), key
    return ds, back


def scalars_match(ds, d: dict, units: dict):
    """Every numeric key of ``d`` is a 0-d variable with that value and the expected units."""
    for key, unit in units.items():
        want = d[key]
        got = float(ds[key].values)
        if want is None:
            assert math.isnan(got), key
        else:
            assert got == pytest.approx(want, rel=1e-15), key
        assert ds[key].attrs["units"] == unit, key


def test_jsonable_is_strict_and_shared():
    from beamgyro.cli import common
    from beamgyro.noise import linear
    from beamgyro.rom import response

    x = {"a": np.array([1.0, np.nan]), "b": (np.float32(2.5), np.int64(3)),
         "c": [float("inf"), {"d": np.bool_(True)}], "e": "text"}
    out = results.jsonable(x)
    assert out == {"a": [1.0, None], "b": [2.5, 3], "c": [None, {"d": True}], "e": "text"}
    assert type(out["b"][1]) is int and type(out["c"][1]["d"]) is bool
    # one sanitiser: the old names are the same function or delegate to it
    assert response._jsonable is results.jsonable
    assert linear._jsonable(x) == out
    assert not hasattr(common, "_clean")


def test_netcdf_attrs_rules():
    out = results.netcdf_attrs({"flag": True, "none": None, "n": np.int64(4), "x": 1.5,
                                "s": "ok", "v": [1.0, 2.0], "nested": {"a": 1}, "empty": []})
    assert out == {"flag": 1, "n": 4, "x": 1.5, "s": "ok", "v": pytest.approx([1.0, 2.0])}
    assert type(out["flag"]) is int and type(out["n"]) is int


def test_write_netcdf_uses_netcdf4_and_is_atomic(tmp_path, dev):
    import netCDF4

    res = statics.pull_in(dev)
    path = results.write_netcdf(res, tmp_path / "p.nc")
    assert path.read_bytes()[:4] == b"\x89HDF"  # netCDF-4 (HDF5) container, not netCDF-3
    with netCDF4.Dataset(path) as nc:
        assert nc.data_model == "NETCDF4"
        # written by the netCDF-C library (netCDF4), not h5netcdf or scipy
        assert "netcdf=" in nc.getncattr("_NCProperties")
        assert nc["voltage_v"].units == "V"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.nc"]  # no temporary left
    with pytest.raises(FileNotFoundError):
        results.write_netcdf(res, tmp_path / "missing" / "p.nc")
    # an unencodable dataset fails without leaving a file behind
    bad = xr.Dataset({"x": ((), 1.0)}, attrs={"bad": object()})
    with pytest.raises((TypeError, ValueError)):
        results.write_netcdf(bad, tmp_path / "bad.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.nc"]


def test_modes(tmp_path, dev):
    res = modes.natural_frequencies(dev, "drive", 3, 3.0)
    ds, back = roundtrip(res, tmp_path)
    assert back["frequencies_hz"].dims == ("mode",)
    assert back["mode"].values.tolist() == [1, 2, 3]
    np.testing.assert_allclose(back["frequencies_hz"], res.frequencies_hz, rtol=1e-15)
    assert back["frequencies_hz"].attrs["units"] == "Hz"
    # mode shapes: ψ(x̂) sampled, normalised (∫ψ² = 1 by the trapezoid rule on 101 points)
    shapes = back["mode_shape"].values
    x = back["x_hat"].values
    np.testing.assert_allclose(shapes[1], res.mode_shapes[1](x), rtol=1e-14)
    np.testing.assert_allclose(np.trapezoid(shapes**2, x), 1.0, rtol=2e-3)
    assert back.attrs["axis"] == "drive" and back.attrs["success"] == 1
    assert float(back["dc_voltage_v"]) == 3.0


def test_frequency_curve(tmp_path, dev):
    res = modes.frequency_vs_dc(dev, "sense", points=8)
    _, back = roundtrip(res, tmp_path)
    np.testing.assert_allclose(back["voltage_v"], res.voltage_v)
    np.testing.assert_allclose(back["frequency_hz"], res.frequency_hz)


def test_statics(tmp_path, dev):
    st = statics.static_deflection(dev, "sense", 10.0)
    _, back = roundtrip(st, tmp_path, "s.nc")
    scalars_match(back, st.to_dict(), {"center_deflection": "1", "tip_deflection": "1",
                                       "unstable_center_deflection": "1",
                                       "beam_end_deflection": "1", "dc_voltage_v": "V",
                                       "rate_deg_s": "deg/s"})
    assert back.attrs["stable"] == 1 and back.attrs["method"] == "exact"
    # beyond pull-in: NaN deflections survive, stable = 0
    far = statics.static_deflection(dev, "drive", 1000.0)
    _, back = roundtrip(far, tmp_path, "far.nc")
    assert math.isnan(float(back["center_deflection"])) and back.attrs["stable"] == 0

    pi = statics.pull_in(dev, "drive", 18.0)
    _, back = roundtrip(pi, tmp_path, "p.nc")
    assert float(back["center_deflection"]) == 1.0 / 3.0  # closed form: a third of the gap
    scalars_match(back, pi.to_dict(), {"voltage_v": "V", "rate_deg_s": "deg/s"})

    cl = statics.contact_limit(dev)
    _, back = roundtrip(cl, tmp_path, "c.nc")
    assert float(back["voltage_v"]) == cl.voltage_v

    curve = statics.static_curve(dev, "drive", points=20)
    _, back = roundtrip(curve, tmp_path, "curve.nc")
    assert back["center_deflection"].dims == ("branch", "voltage_v")
    np.testing.assert_array_equal(back["center_deflection"].sel(branch="unstable"),
                                  curve.unstable)
    # both branches meet at pull-in, w_c = 1/3
    assert back["center_deflection"].isel(voltage_v=-1).values.tolist() == [1 / 3, 1 / 3]
    assert float(back["pull_in_v"]) == pytest.approx(statics.pull_in(dev).voltage_v,
                                                     rel=1e-14)


def test_rotating(tmp_path, rom, dev):
    fr = rotating.modal_frequencies(rom, 180.0)
    _, back = roundtrip(fr, tmp_path, "f.nc")
    d = fr.to_dict()
    scalars_match(back, d, {"lower_hz": "Hz", "upper_hz": "Hz", "split_hz": "Hz",
                            "rate_deg_s": "deg/s"})
    np.testing.assert_allclose(back["inertial_hz"], d["inertial_hz"], rtol=1e-15)
    assert back.attrs["stable"] == 1

    sf = rotating.scale_factor(rom)
    _, back = roundtrip(sf, tmp_path, "sf.nc")
    scalars_match(back, sf.to_dict(), {"scale_factor_hz_per_deg_s": "Hz/(deg/s)",
                                       "split_at_1_deg_s_hz": "Hz", "mismatch_hz": "Hz",
                                       "split_change_at_1_deg_s_hz": "Hz"})

    band = rotating.instability_band(rom)
    _, back = roundtrip(band, tmp_path, "band.nc")
    scalars_match(back, band.to_dict(), {"lower_rate_deg_s": "deg/s",
                                         "upper_rate_deg_s": "deg/s"})
    assert back.attrs["has_band"] == int(band.lower_rate_deg_s is not None)
    none = rotating.InstabilityBand(None, None)
    _, back = roundtrip(none, tmp_path, "none.nc")
    assert math.isnan(float(back["lower_rate_deg_s"])) and back.attrs["has_band"] == 0

    tu = rotating.TuningResult(10.7, 3.0, 1234.5)
    _, back = roundtrip(tu, tmp_path, "tune.nc")
    scalars_match(back, tu.to_dict(), {"drive_dc_v": "V", "sense_dc_v": "V",
                                       "frequency_hz": "Hz"})

    cp = rotating.characteristic_polynomial(rom)
    _, back = roundtrip(cp, tmp_path, "cp.nc")
    assert [float(back[k]) for k in ("h4", "h20", "h22", "c0", "c2", "c4")] == [
        cp.h4, cp.h20, cp.h22, cp.c0, cp.c2, cp.c4]

    sw = rotating.frequency_sweep(rom, np.array([0.0, 100.0, 200.0]))
    _, back = roundtrip(sw, tmp_path, "sweep.nc")
    np.testing.assert_allclose(back["split_hz"], back["upper_hz"] - back["lower_hz"])
    assert back["rate_deg_s"].values.tolist() == [0.0, 100.0, 200.0]


def _check_response(res, tmp_path):
    ds, back = roundtrip(res, tmp_path, "resp.nc")
    d = res.to_dict()
    pname = res.branches[0].parameter_name
    # independent reference: the JSON shape, branch by branch
    for i, b in enumerate(d["branches"]):
        sel = back.where(back["branch"] == i, drop=True)
        np.testing.assert_allclose(sel[pname], b[pname], rtol=1e-15)
        np.testing.assert_allclose(sel["drive_amplitude"], b["drive_amplitude"], rtol=1e-15)
        np.testing.assert_allclose(sel["sense_dynamic_amplitude"],
                                   b["sense_dynamic_amplitude"], rtol=1e-15)
    stable = [s for b in d["branches"] for s in b["stable"]]
    assert back["stable"].values.tolist() == stable
    assert back.sizes["point"] == d["n_points"]
    np.testing.assert_allclose(back[f"fold_{pname}"], [f[pname] for f in d["folds"]])
    for k, v in d["fixed"].items():
        assert float(back[k]) == v
    assert back.attrs["kind"] == res.kind and back.attrs["method"] == res.method
    assert back[pname].attrs["units"] == {"sigma_hz": "Hz", "vac_v": "V"}[pname]
    return back


def test_response_perturbation(tmp_path, rom):
    from beamgyro.perturbation import force_response, frequency_response

    fr = frequency_response(rom, vac=1.2, sigma_hz=(-200.0, 100.0))
    back = _check_response(fr, tmp_path)
    assert back.sizes["fold"] == len(fr.folds) >= 1 and "multipliers_abs_max" not in back
    assert float(back["vac_v"]) == 1.2 and back["vac_v"].attrs["units"] == "V"
    fo = force_response(rom, -147.0, vac_max=1.0)
    back = _check_response(fo, tmp_path)
    assert float(back["sigma_hz"]) == -147.0


def test_response_shooting(tmp_path, rom):
    from beamgyro.shooting import force_response

    res = force_response(rom, -245.0, vac_max=0.6)
    back = _check_response(res, tmp_path)
    mam = [m for b in res.to_dict()["branches"] for m in b["multipliers_abs_max"]]
    np.testing.assert_allclose(back["multipliers_abs_max"], mam, rtol=1e-15)


def test_response_empty_has_zero_points(tmp_path):
    from beamgyro.rom.response import ResponseResult

    res = ResponseResult("frequency-response", "perturbation", [], [], {"vac_v": 1.0}, False,
                         "no steady state found")
    _, back = roundtrip(res, tmp_path)
    assert back.sizes["point"] == 0 and back.attrs["success"] == 0
    assert back.attrs["swept_parameter"] == "sigma_hz"


def test_perturbation_extras(tmp_path, rom):
    from beamgyro.perturbation import MultivaluednessOnset, effective_nonlinearity_curve

    mv = MultivaluednessOnset(0.9, -120.0, 0.3, 0.001, 0.2, True, "ok")
    _, back = roundtrip(mv, tmp_path, "mv.nc")
    scalars_match(back, mv.to_dict(), {"vac_v": "V", "sigma_hz": "Hz",
                                       "drive_amplitude": "1"})
    curve = effective_nonlinearity_curve(rom, points=5)
    _, back = roundtrip(curve, tmp_path, "tau.nc")
    np.testing.assert_allclose(back["tau"], curve.tau)


def test_dynamics(tmp_path, rom):
    from beamgyro import dynamics as dy

    sim = dy.simulate(rom, 0.3, 500.0, (0.5, 0.0, 0.0, 0.0), 5, classify=False)
    _, back = roundtrip(sim, tmp_path, "sim.nc")
    d = sim.to_dict()
    np.testing.assert_allclose(back["t_hat"], d["t"], rtol=1e-15)
    np.testing.assert_allclose(back["drive"], d["drive"], rtol=1e-15)
    np.testing.assert_allclose(back["sense_velocity"], d["sense_velocity"], rtol=1e-15)
    np.testing.assert_allclose(back["cycle"], np.asarray(d["t"]) / d["period"], rtol=1e-15)
    np.testing.assert_allclose(back["initial"], d["initial"], rtol=1e-15)
    assert back["component"].values.tolist() == list(results.PHASE)
    assert back.attrs["outcome"] == d["outcome"]
    if d["pull_in_cycle"] is None:
        assert "pull_in_cycle" not in back.attrs
    else:
        assert back.attrs["pull_in_cycle"] == d["pull_in_cycle"]
        assert float(back["pull_in_time_s"]) == d["pull_in_time_s"]

    bounded = dy.simulate(rom, 1.2, -132.0, (0.27, 0.0648, 0.0008, 0.0), 20)
    _, back = roundtrip(bounded, tmp_path, "sim2.nc")
    d = bounded.to_dict()
    assert back.sizes["attractor"] == len(d["attractors"])
    for i, a in enumerate(d["attractors"]):
        assert float(back["attractor_drive_amplitude"][i]) == a["drive_amplitude"]
        assert float(back["attractor_max_multiplier"][i]) == a["max_multiplier"]
        np.testing.assert_allclose(back["attractor_poincare"][i], a["poincare"])
    assert math.isnan(float(back["pull_in_time"]))

    b = dy.basin(rom, 0.3, 500.0, grid=(6, 5), cycles=10)
    _, back = roundtrip(b, tmp_path, "basin.nc")
    d = b.to_dict()
    assert back["labels"].dims == ("wcdot", "wc")
    assert back["labels"].values.tolist() == d["labels"]
    assert back["converged"].values.tolist() == d["converged"]
    np.testing.assert_allclose(back["wc"], d["wc"])
    scalars_match(back, d, {"safe_fraction": "1", "sigma_hz": "Hz", "vac_v": "V",
                            "safe_area_ratio": "1"})
    np.testing.assert_allclose(back["integrity"], d["integrity"])

    sep = dy.separatrix(rom, points=40)
    _, back = roundtrip(sep, tmp_path, "sep.nc")
    d = sep.to_dict()
    np.testing.assert_allclose(back["curve"], d["curve"], rtol=1e-15)
    np.testing.assert_allclose(back["saddle"], d["saddle"])
    for i, br in enumerate(d["branches"]):
        np.testing.assert_allclose(back["branches"].where(back["branch"] == i, drop=True),
                                   br)
    # saddle: real eigenvalues of opposite signs
    se = back["saddle_eigenvalues_real"].values
    assert np.all(back["saddle_eigenvalues_imag"].values == 0) and se.min() < 0 < se.max()

    th = dy.ThresholdResult("wcdot", 0.1, (0.09, 0.11), "pull-in", "attractor 0", 1e-3, 7,
                            True, "ok")
    _, back = roundtrip(th, tmp_path, "th.nc")
    assert back["bracket"].sel(bound="upper").item() == 0.11 and back.attrs["evaluations"] == 7

    dp = dy.DynamicPullInResult("drive", False, 9.0, 10.0, 0.9, 1e-7, 3.5, True, "ok")
    _, back = roundtrip(dp, tmp_path, "dp.nc")
    scalars_match(back, dp.to_dict(), {"voltage_v": "V", "static_pull_in_v": "V",
                                       "ratio": "1", "tolerance_v": "V"})
    assert back.attrs["damped"] == 0


def test_every_result_type_has_to_xarray():
    import dataclasses
    import importlib

    # parts of a result (saved with it), the lead's periodic-orbit types, table rows
    exempt = {"ResponseBranch", "ResponsePoint", "ReproductionRow"}
    missing = []
    for name in ("modes", "statics", "rotating", "response", "dynamics", "perturbation",
                 "shooting", "noise", "numerics.orbit"):
        mod = importlib.import_module(f"beamgyro.{name}")
        for attr in mod.__all__:
            cls = getattr(mod, attr)
            # its own JSON shape (every result has the base's to_dict, beamgyro._core.result)
            if isinstance(cls, type) and dataclasses.is_dataclass(cls) \
                    and "to_dict" in vars(cls) and attr not in exempt \
                    and not hasattr(cls, "to_xarray"):
                missing.append(f"{name}.{attr}")
    assert missing == []
