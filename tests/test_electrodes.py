"""Per-axis electrode geometry (issue 22, item 7).

``[electrodes]`` drive_electrode_length / _width and sense_electrode_length / _width override
the shared length / width for one axis. References: the closed-form lumped parallel-plate
pull-in V_P = sqrt(8 k g³ / (27 ε A)) of a rigid plate on a spring, with k the exact static
stiffness of the cantilever at the body's centre of mass, k = EI / (L³/3 + e L² + e² L) (the
exact statics of the linear structure at zero rate is that spring), and the definition of β.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import other_device
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.design.fields import FIELDS, apply_changes
from beamgyro.design.process import changes_from_factors, parse_tolerances
from beamgyro.device import Device, DeviceError
from beamgyro.fem.mesh import SolidGeometry, electrode_patch
from beamgyro.statics import pull_in
from beamgyro.structure.groups import nondimensionalize

runner = CliRunner()


def _per_axis(dev: Device, **keys: float) -> Device:
    data = dev.model_dump()
    data["electrodes"].update(keys)
    return Device(**data)


def _lumped_pull_in(dev: Device, axis: str) -> float:
    """sqrt(8 k g³ / (27 ε A)) with the exact point stiffness at the centre of mass."""
    b, mat, el = dev.beam, dev.material, dev.electrodes
    a, t = b.width, b.thickness
    ei = mat.youngs_modulus * (a * t**3 if axis == "drive" else t * a**3) / 12.0
    L, e = b.length, dev.eccentricity
    k = ei / (L**3 / 3 + e * L**2 + e**2 * L)
    g = el.drive_gap if axis == "drive" else el.sense_gap
    area = {"drive": el.drive_area, "sense": el.sense_area}[axis]
    return math.sqrt(8 * k * g**3 / (27 * el.permittivity * area))


@pytest.fixture
def split():
    """The designer device with an out-of-plane drive plate under the whole body (300 x 300 um)
    and a side sense electrode (300 x 30 um: the body's sidewall)."""
    return _per_axis(other_device("designer"), drive_electrode_width=300e-6,
                     sense_electrode_length=250e-6)


def test_old_keys_give_identical_devices(any_device):
    el = any_device.electrodes
    same = _per_axis(any_device, drive_electrode_length=el.length, drive_electrode_width=el.width,
                     sense_electrode_length=el.length, sense_electrode_width=el.width)
    g0, g1 = nondimensionalize(any_device), nondimensionalize(same)
    assert (g0.beta_drive, g0.beta_sense) == (g1.beta_drive, g1.beta_sense)
    assert el.drive_area == el.sense_area == el.length * el.width == el.area
    for axis in ("drive", "sense"):
        assert pull_in(same, axis).voltage_v == pull_in(any_device, axis).voltage_v
    # without the shared keys, both axes given: the same device again
    data = same.model_dump()
    data["electrodes"].update(length=None, width=None)
    g2 = nondimensionalize(Device(**data))
    assert (g2.beta_drive, g2.beta_sense) == (g0.beta_drive, g0.beta_sense)


def test_each_axis_uses_its_own_area(split, any_device):
    el = split.electrodes
    assert el.drive_area == pytest.approx(300e-6 * 300e-6, rel=1e-15)
    assert el.sense_area == pytest.approx(250e-6 * 30e-6, rel=1e-15)
    assert math.isnan(el.area)
    groups = nondimensionalize(split)
    L, b = split.beam, split.material
    ei_w = b.youngs_modulus * L.width * L.thickness**3 / 12
    for axis, gap in (("drive", el.drive_gap), ("sense", el.sense_gap)):
        beta = el.permittivity * el.axis_area(axis) * L.length**3 / (2 * ei_w * gap**3)
        assert getattr(groups, f"beta_{axis}") == pytest.approx(beta, rel=1e-14)
    for dev in (split, any_device):
        for axis in ("drive", "sense"):
            assert pull_in(dev, axis).voltage_v == pytest.approx(_lumped_pull_in(dev, axis),
                                                                 rel=1e-9)
    # only the drive plate changed: the sense pull-in is that of the shared-key device scaled
    # by sqrt(A ratio), the drive one by sqrt(30/300)
    base = other_device("designer")
    ratio = pull_in(split, "drive").voltage_v / pull_in(base, "drive").voltage_v
    assert ratio == pytest.approx(math.sqrt(30 / 300), rel=1e-9)
    ratio = pull_in(split, "sense").voltage_v / pull_in(base, "sense").voltage_v
    assert ratio == pytest.approx(math.sqrt(300 / 250), rel=1e-9)


def test_missing_dimension_is_one_line_and_precedence_is_per_axis():
    base = other_device("designer").model_dump()
    el = dict(base["electrodes"], length=None, drive_electrode_length=200e-6)
    with pytest.raises(DeviceError, match=r"^electrodes\.length: required value is missing "
                       r"\(or give both drive_electrode_length and sense_electrode_length\)$"):
        Device(**(base | {"electrodes": el}))
    ok = Device(**(base | {"electrodes": el | {"sense_electrode_length": 100e-6}}))
    assert ok.electrodes.dimension("drive", "length") == 200e-6
    assert ok.electrodes.dimension("sense", "length") == 100e-6
    assert ok.electrodes.dimension("sense", "width") == ok.electrodes.width
    with pytest.raises(DeviceError, match=r"electrodes\.drive_electrode_width = -1"):
        Device(**(base | {"electrodes": el | {"sense_electrode_length": 1e-4,
                                              "drive_electrode_width": -1.0}}))


def test_toml_round_trip_device_show_and_init(split, tmp_path):
    path = split.save_toml(tmp_path / "split.toml")
    back = Device.from_toml(path)
    assert back.electrodes == split.electrodes
    shown = runner.invoke(app, ["device", "show", "--device", str(path), "--json"])
    assert shown.exit_code == 0, shown.output
    el = json.loads(shown.stdout)["electrodes"]
    assert el["drive_area"] == split.electrodes.drive_area
    assert el["sense_area"] == split.electrodes.sense_area
    assert el["drive_electrode_width"] == 300e-6 and el["sense_electrode_width"] is None
    init = tmp_path / "new.toml"
    assert runner.invoke(app, ["device", "init", str(init)]).exit_code == 0
    text = init.read_text()
    assert "drive_electrode_length" in text and "sense_electrode_width" in text
    assert Device.from_toml(init).electrodes == Device.thesis().electrodes
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('length = "80 um"', 'drive_electrode_length = "80 um"'))
    res = runner.invoke(app, ["device", "show", "--device", str(bad)])
    assert res.exit_code == 2 and "electrodes.length" in res.output
    assert len([ln for ln in res.output.splitlines() if ln.strip()]) == 1


def test_fem_patches_are_per_axis(split):
    geo = SolidGeometry.from_device(split)
    for axis in ("drive", "sense"):
        p = electrode_patch(geo, split, axis)
        assert p.area * p.area_scale == pytest.approx(split.electrodes.axis_area(axis),
                                                      rel=1e-12)
        length = split.electrodes.dimension(axis, "length")
        assert p.x_range[1] - p.x_range[0] == pytest.approx(length, rel=1e-12)


def test_fields_and_over_etch_reach_the_per_axis_keys(split):
    for key in ("drive_electrode_length", "drive_electrode_width", "sense_electrode_length",
                "sense_electrode_width"):
        assert f"electrodes.{key}" in FIELDS
    wider = apply_changes(split, {"electrodes.sense_electrode_width": "40 um"})
    assert wider.electrodes.sense_area == pytest.approx(250e-6 * 40e-6, rel=1e-14)
    assert wider.electrodes.drive_area == split.electrodes.drive_area
    tols = parse_tolerances(["process.over_etch=0.05um"], split)
    delta = 0.1e-6
    ch = changes_from_factors(split, tols, np.array([[delta]]))[0]
    assert ch["electrodes.sense_electrode_length"] == pytest.approx(250e-6 - 2 * delta)
    assert ch["electrodes.length"] == pytest.approx(300e-6 - 2 * delta)
    assert "electrodes.drive_electrode_length" not in ch  # not given: follows length
    assert "electrodes.drive_electrode_width" not in ch  # widths: the device layer
    # a device written with per-axis keys equal to the shared ones samples the same designs
    base = other_device("designer")
    el = base.electrodes
    same = _per_axis(base, drive_electrode_length=el.length, sense_electrode_length=el.length)
    d0 = apply_changes(base, changes_from_factors(base, tols, np.array([[delta]]))[0])
    d1 = apply_changes(same, changes_from_factors(same, tols, np.array([[delta]]))[0])
    assert d0.electrodes.drive_area == d1.electrodes.drive_area
    assert d0.electrodes.sense_area == d1.electrodes.sense_area
