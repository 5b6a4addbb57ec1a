"""CLI tests of ``beamgyro frequency-response`` and ``beamgyro force-response``."""

from __future__ import annotations

import json
from functools import lru_cache

import pytest
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.device import Device
from beamgyro.perturbation import force_response, frequency_response
from beamgyro.rom.reduced import ReducedOrderModel

runner = CliRunner()
_original = ReducedOrderModel.from_device.__func__


@lru_cache(maxsize=8)
def _cached(key: str) -> ReducedOrderModel:
    return _original(ReducedOrderModel, Device.model_validate_json(key))


@pytest.fixture(autouse=True)
def fast_rom(monkeypatch):
    """Building the ROM costs seconds; reuse it across CLI invocations of this module."""

    def from_device(cls, device, n_modes=1, check=True):
        if n_modes != 1:
            return _original(cls, device, n_modes, check)
        if check:
            from beamgyro.statics import check_operating_point

            check_operating_point(device)
        return _cached(device.model_dump_json())

    monkeypatch.setattr(ReducedOrderModel, "from_device", classmethod(from_device))


def _json(args: list[str]) -> dict:
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_frequency_response_json_shape_and_values():
    d = _json(["frequency-response", "--method", "perturbation", "--vac", "0.7",
               "--sigma-min", "-250", "--sigma-max", "100", "--json"])
    assert d["kind"] == "frequency-response" and d["method"] == "perturbation"
    assert d["success"] is True
    b = d["branches"][0]
    for key in ("sigma_hz", "drive_amplitude", "sense_amplitude", "stable",
                "drive_dynamic_amplitude", "sense_dynamic_amplitude"):
        assert len(b[key]) == len(b["sigma_hz"])
    assert b["sigma_hz"][0] == pytest.approx(-250.0) or b["sigma_hz"][-1] == pytest.approx(-250.0)
    assert len(d["folds"]) == 2
    assert {"sigma_hz", "drive_amplitude", "sense_amplitude"} <= set(d["folds"][0])
    # the command is one library call
    lib = frequency_response(ReducedOrderModel.from_device(Device.thesis()), vac=0.7,
                             sigma_hz=(-250.0, 100.0))
    assert [f["sigma_hz"] for f in d["folds"]] == pytest.approx(
        [f.parameter for f in lib.folds], rel=1e-9)


def test_force_response_json_has_vac_and_the_fold_voltages():
    d = _json(["force-response", "--sigma", "-147", "--vac-max", "2.5", "--json"])
    assert d["kind"] == "force-response"
    assert "vac_v" in d["branches"][0] and "sigma_hz" not in d["branches"][0]
    assert d["fixed"]["sigma_hz"] == -147.0
    lib = force_response(ReducedOrderModel.from_device(Device.thesis()), -147.0, vac_max=2.5)
    assert sorted(f["vac_v"] for f in d["folds"]) == pytest.approx(
        sorted(f.parameter for f in lib.folds), rel=1e-9)


def test_operating_point_options_and_plot(tmp_path):
    png = tmp_path / "fr.png"
    res = runner.invoke(app, ["frequency-response", "--vac", "0.3", "--rate", "1800",
                              "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert png.stat().st_size > 10_000
    assert "folds" not in res.output  # single-valued at 0.3 V: no fold table
    d = _json(["frequency-response", "--vac", "0.3", "--rate", "1800", "--json"])
    assert d["fixed"]["rate_deg_s"] == pytest.approx(1800.0)
    assert max(max(b["sense_amplitude"]) for b in d["branches"]) > 0.02


def test_bad_input_is_one_line_and_exit_2():
    res = runner.invoke(app, ["frequency-response", "--sigma-min", "10", "--sigma-max", "5"])
    assert res.exit_code == 2
    assert res.output.startswith("error: --sigma-max")
    res = runner.invoke(app, ["force-response", "--sigma", "-100", "--vac-max", "-1"])
    assert res.exit_code == 2 and "--vac-max" in res.output
    res = runner.invoke(app, ["frequency-response", "--drive-dc", "100"])
    assert res.exit_code == 2 and "pull-in" in res.output
