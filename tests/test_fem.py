"""3D finite elements (beamgyro.fem) against independent references: skfem's own assembly,
the analytic Euler-Bernoulli cantilever, the closed-form parallel-plate pull-in of a linear
structure, the 1D exact model, mirror symmetry and the crystal compliance of silicon.

All meshes are coarse (levels 0-2 of small problems) to keep the file within its time budget.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from beamgyro.cli import app
from beamgyro.device import Device, DeviceError
from beamgyro.fem.elasticity import (
    SILICON_CUBIC_GPA,
    MaterialOptions,
    assemble,
    axial_youngs_modulus,
    stiffness_tensor,
)
from beamgyro.fem.mesh import MeshOptions, build_mesh
from beamgyro.fem.modal import ModalOptions, fem_modes
from beamgyro.fem.refine import refinement_study, richardson
from beamgyro.fem.static import FemStaticOptions, fem_static

BETA1_L = 1.8751040687  # first root of cos x cosh x = -1 (clamped-free beam)


def _bare(length: float = 400e-6, width: float = 10e-6, thickness: float = 10e-6) -> Device:
    d = Device.thesis().model_dump()
    d["body"] = None
    d["beam"] = {"length": length, "width": width, "thickness": thickness}
    return Device(**d)


def _euler_bernoulli_hz(dev: Device, axis: str) -> float:
    b = dev.beam
    h = b.thickness if axis == "drive" else b.width
    ei_over_m = dev.material.youngs_modulus * h**2 / (12.0 * dev.material.density)
    return BETA1_L**2 / (2 * math.pi * b.length**2) * math.sqrt(ei_over_m)


def test_richardson_recovers_order_and_limit():
    f = [1.0 + 0.3 * h**1.7 for h in (1.0, 0.5, 0.25)]
    ext, err, p = richardson(f)
    assert p == pytest.approx(1.7, rel=1e-12)
    assert ext == pytest.approx(1.0, abs=1e-12)
    assert err == pytest.approx(0.3 * 0.25**1.7, rel=1e-9)


@pytest.mark.parametrize("element", ["hex2", "tet2"])
def test_vectorized_assembly_equals_skfem_forms(element):
    dev = Device.thesis()
    solid = build_mesh(dev, MeshOptions(level=0, element=element, aspect=50.0))
    mat = MaterialOptions(body_stiffness_factor=3.0 if element == "tet2" else 1.0)
    fast, ref = assemble(dev, solid, mat), assemble(dev, solid, mat, assembly="skfem")
    for a, b in ((fast.stiffness, ref.stiffness), (fast.mass, ref.mass)):
        assert abs(a - b).max() <= 1e-12 * abs(b).max()
    # the mass matrix integrates the density: u = e_x gives the total mass
    ex = np.zeros(fast.mass.shape[0])
    ex[0::3] = 1.0
    g = solid.geometry
    volume = g.length * g.width * g.thickness + g.body_length * g.body_width * g.body_thickness
    assert ex @ fast.mass @ ex == pytest.approx(dev.material.density * volume, rel=1e-12)


def test_bare_cantilever_converges_to_euler_bernoulli():
    """Levels 0-2 of a slender bare beam: the observed order is that of a singular problem
    (1 < p < 4.5) and the finest FE frequency is within the discretisation error the study
    predicts (2 x estimate) plus the 3D/shear effects of a beam with L/b = 40, ~(b/L)²/2."""
    dev = _bare()
    opts = ModalOptions(MeshOptions(level=0, body=False, aspect=8.0), count=2)
    est, results = refinement_study(dev, opts, (0, 1, 2))
    f_eb = _euler_bernoulli_hz(dev, "drive")
    assert 1.0 < est.drive_order < 4.5
    finest = results[-1]
    model = 0.5 * (dev.beam.thickness / dev.beam.length) ** 2
    assert abs(finest.drive_frequency_hz - f_eb) <= 2 * est.drive_error_hz + model * f_eb
    # the extrapolated value: the 3D/shear effects plus its own uncertainty (the estimate)
    assert abs(est.drive_extrapolated_hz / f_eb - 1) <= model + est.drive_error_hz / f_eb
    # coarser meshes are stiffer (conforming elements converge from above)
    assert est.drive_hz[0] > est.drive_hz[1] > est.drive_hz[2] > f_eb * (1 - model)
    # square section: the drive and sense modes are a degenerate pair
    assert finest.sense_frequency_hz == pytest.approx(finest.drive_frequency_hz, rel=1e-8)


def test_thesis_device_against_1d_model():
    """Level 1 of the thesis device: FE and the 1D exact model agree within 0.5 %: the beam is
    slender (shear/3D effects ~ (b/L)² ≈ 6e-4), the level-1 discretisation error is ≈ 0.1 %
    (its estimate is checked too) and the body's own flexibility is small (checked by the
    stiffened body)."""
    dev = Device.thesis()
    res = fem_modes(dev, ModalOptions(MeshOptions(level=1), count=4))
    assert res.success
    assert res.types[:3] == ("bending-sense", "bending-drive", "torsion")
    for axis in ("drive", "sense"):
        assert abs(res.relative_difference_1d(axis)) < 5e-3
    stiff = fem_modes(dev, ModalOptions(MeshOptions(level=1), MaterialOptions(
        body_stiffness_factor=1e3), count=2))
    for axis in ("drive", "sense"):
        gain = stiff.frequency(axis) / res.frequency(axis) - 1
        assert 0 <= gain < 2e-3  # a stiffer body can only raise the frequency


def test_swapping_width_and_thickness_swaps_drive_and_sense():
    a, b = 8e-6, 12e-6
    one = fem_modes(_bare(width=a, thickness=b), ModalOptions(MeshOptions(0, body=False),
                                                               count=2))
    two = fem_modes(_bare(width=b, thickness=a), ModalOptions(MeshOptions(0, body=False),
                                                               count=2))
    assert one.drive_frequency_hz == pytest.approx(two.sense_frequency_hz, rel=1e-7)
    assert one.sense_frequency_hz == pytest.approx(two.drive_frequency_hz, rel=1e-7)
    assert one.drive_frequency_hz > one.sense_frequency_hz  # thicker along z: stiffer drive


def test_static_small_voltage_and_lumped_pull_in():
    """Small V: the FE centre deflection is the 1D linear compliance's within the level-0
    discretisation error (FE stiffer by < 2 %), and w ∝ V². Lumped gap: the FE pull-in is the
    parallel-plate one of a linear structure, at s = g/3 with V_PI² = 4 g³ V₀² /
    (27 s₀ (g − s₀)²) from the deflection s₀ at V₀."""
    dev = Device.thesis()
    opts = FemStaticOptions(MeshOptions(level=0), gap="lumped", pull_in=True)
    r1 = fem_static(dev, "sense", 2.0, opts)
    r2 = fem_static(dev, "sense", 4.0, FemStaticOptions(MeshOptions(level=0), pull_in=False))
    assert r1.success and r2.success
    assert 0.98 < r1.center_deflection / r1.exact_1d_center_deflection < 1.0
    assert r2.electrode_deflection / r1.electrode_deflection == pytest.approx(4.0, rel=2e-2)
    s0 = r1.electrode_deflection
    v_pi = math.sqrt(4 * 2.0**2 / (27 * s0 * (1 - s0) ** 2))
    assert r1.pull_in_deflection == pytest.approx(1 / 3, abs=2e-3)
    assert r1.pull_in_v == pytest.approx(v_pi, rel=1e-4)
    beyond = fem_static(dev, "sense", 1.05 * r1.pull_in_v, FemStaticOptions(
        MeshOptions(level=0), gap="lumped", pull_in=False))
    assert not beyond.success and beyond.outcome == "contact"


def test_silicon_110_axial_modulus():
    """E along ⟨110⟩ from the cubic compliances: 1/E = S11 − (S11 − S12 − S44/2)/2."""
    c11, c12, c44 = (1e9 * v for v in SILICON_CUBIC_GPA)
    s11 = (c11 + c12) / ((c11 - c12) * (c11 + 2 * c12))
    s12 = -c12 / ((c11 - c12) * (c11 + 2 * c12))
    s44 = 1 / c44
    e110 = 1 / (s11 - 0.5 * (s11 - s12 - 0.5 * s44))
    c = stiffness_tensor(Device.thesis(), MaterialOptions("silicon-110"))
    assert axial_youngs_modulus(c) == pytest.approx(e110, rel=1e-12)
    assert axial_youngs_modulus(c, 2) == pytest.approx(1 / s11, rel=1e-12)  # [001]
    assert e110 == pytest.approx(169.1e9, rel=2e-3)


def test_bad_inputs_are_device_errors():
    with pytest.raises(DeviceError, match="level"):
        MeshOptions(level=7)
    with pytest.raises(DeviceError, match="poisson"):
        MaterialOptions(poisson_ratio=0.5)
    d = Device.thesis().model_dump()
    d["body"]["model"] = "tip-point-mass"
    with pytest.raises(DeviceError, match="body.model"):
        build_mesh(Device(**d))


def test_cli_fem_modes_and_static(tmp_path):
    xr = pytest.importorskip("xarray")
    runner = CliRunner()
    nc, png = tmp_path / "m.nc", tmp_path / "m.png"
    res = runner.invoke(app, ["fem", "modes", "--refine", "0", "--count", "4", "--json",
                              "--save", str(nc), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    ds = xr.open_dataset(nc)
    assert float(ds["drive_frequency_hz"]) == out["drive_frequency_hz"]
    assert ds["frequencies_hz"].attrs["units"] == "Hz"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out["refinement"]["error_level"] == 0
    assert {"drive_frequency_hz", "sense_frequency_hz", "modes", "dofs", "element",
            "refinement"} <= set(out)
    assert all({"type", "frequency_hz"} <= set(m) for m in out["modes"])
    assert out["modes"][0]["type"] == "torsion"
    res = runner.invoke(app, ["fem", "static", "--dc", "200", "--refine", "0",
                              "--no-pull-in", "--json"])
    assert res.exit_code == 1, res.output
    out = json.loads(res.stdout)
    assert out["outcome"] == "contact" and out["success"] is False
    res = runner.invoke(app, ["fem", "modes", "--refine", "5"])
    assert res.exit_code == 2 and res.stdout == ""


def test_silicon_110_beam_bends_like_isotropic_with_e110():
    """Bending strains the beam along x, so cubic silicon with the beam along ⟨110⟩ has the
    first bending frequencies of an isotropic beam with E = E⟨110⟩ (to the small effect of the
    different shear moduli, < 0.1 % at L/b = 40)."""
    dev = _bare()
    si = fem_modes(dev, ModalOptions(MeshOptions(0, body=False), MaterialOptions(
        "silicon-110"), count=2))
    e110 = si.axial_youngs_modulus_pa
    iso_dev = dev.model_copy(update={"material": {"youngs_modulus": e110,
                                                  "density": dev.material.density}})
    iso = fem_modes(iso_dev, ModalOptions(MeshOptions(0, body=False), count=2))
    for axis in ("drive", "sense"):
        assert si.frequency(axis) == pytest.approx(iso.frequency(axis), rel=1e-3)
