"""Report section of the 3D finite-element cross-check: FE vs the 1D exact model per geometry.

Geometries (:func:`beamgyro.fem.compare.default_variants`): the device, a slender variant, a
short thick beam with the body, the same beam bare and a stub. FE at level 1 (two-level
refinement estimate from levels 0 and 1) and the device's FE pull-in at level 0. The numbers
are cached on disk (:func:`beamgyro.fem.compare.compare_geometries`): a report with a warm
cache spends well under a second here; the first one computes them (about 10-25 s on two
cores).
"""

from __future__ import annotations

from beamgyro.device import Device, DeviceError
from beamgyro.fem.compare import compare_geometries, default_variants, trust_limit
from beamgyro.report.base import ReproductionRow, Section, Table, fmt

__all__ = ["ORDER", "ROWS", "SECTIONS", "fem_rows", "fem_section"]

ORDER = 90


def _pct(x: float) -> str:
    return f"{100 * x:+.3f} %"


def _error(r) -> float:
    return max(r.fe_error_drive_hz / r.fe_drive_hz, r.fe_error_sense_hz / r.fe_sense_hz)


def fem_section(device: Device) -> Section:
    """FE vs 1D relative differences of the first drive and sense frequencies per geometry.

    Also the body-flexibility part, the discretisation error, and the FE pull-in.

    Parameters
    ----------
    device : Device
        The device (its variants are :func:`beamgyro.fem.compare.default_variants`).

    Returns
    -------
    Section
        The report section (a "not available" note for a device whose body cannot be
        meshed).
    """
    try:
        rows, pins = compare_geometries(default_variants(device))
    except DeviceError as exc:  # e.g. a point-mass body model: no solid to mesh
        return Section("3D finite-element cross-check", [f"Not available: {exc}"])
    drive = pins["drive"]
    lumped = drive["fe_lumped_v"] / drive["exact_v"] - 1
    local = drive["fe_local_v"] / drive["fe_lumped_v"] - 1
    table = Table(
        ["geometry", "L/max(a,b)", "1D drive / sense [Hz]", "FE − 1D drive", "FE − 1D sense",
         "stiff body: drive / sense", "FE error est.", "DOF"],
        [[r.name, fmt(r.slenderness, 3),
          f"{fmt(r.exact_drive_hz, 7)} / {fmt(r.exact_sense_hz, 7)}",
          _pct(r.relative("drive")), _pct(r.relative("sense")),
          f"{_pct(r.relative('drive', 'rigid'))} / {_pct(r.relative('sense', 'rigid'))}",
          f"±{100 * _error(r):.2f} %", str(r.dofs)]
         for r in rows])
    pin = Table(["axis", "1D exact V_PI [V]", "FE local gap [V]", "FE lumped gap [V]"],
                [[ax, fmt(p["exact_v"], 7), f"{fmt(p['fe_local_v'], 7)} "
                  f"({_pct(p['fe_local_v'] / p['exact_v'] - 1)})",
                  f"{fmt(p['fe_lumped_v'], 7)} ({_pct(p['fe_lumped_v'] / p['exact_v'] - 1)})"]
                 for ax, p in pins.items()])
    return Section("3D finite-element cross-check (scikit-fem)", [
        "Beam and body meshed as one isotropic elastic solid (ν = 0.22, 27-node hexahedra, "
        "clamped face at x = 0; docs/fem.md), level 1; the error estimate is the Richardson "
        "estimate from levels 0 and 1 (assumed order 1.5, the order observed on the thesis "
        "device). 'stiff body' repeats FE with the body's cells 1000 × stiffer, the 1D "
        "model's rigid body: the difference from the FE column is the body's own "
        "flexibility.",
        table,
        trust_limit(rows) + " The 1D Rayleigh beam omits shear deformation and the "
        "3D stress state at the clamp and at the beam-body joint; they grow like (b/L)² and "
        "become visible (tenths of a percent) at L/b ≈ 10; the stub shows where the 1D "
        "model stops being trustworthy (L/b ≲ 5).",
        "Static pull-in of the device (FE level 0; pressure ε V²/(2 (g − w)²) on the "
        "electrode patch of the body face, pull-in by displacement control): with the "
        "lumped gap the FE reproduces the 1D lumped relation at w = g/3; the local gap "
        "(the body rotates, so the gap varies along the electrode) lowers V_PI. Level 0 "
        "is stiff in V_PI by about the level-0 error of the frequencies (V_PI ∝ √k); on "
        f"this device the lumped FE value differs from the 1D one by {_pct(lumped)} (drive) "
        f"and the local-gap effect (local vs lumped FE gap) is {_pct(local)}.",
        pin,
    ])


def fem_rows() -> list[ReproductionRow]:
    """Table 3.2's static pull-in against the 3D FE solid of the thesis device.

    Lumped gap, as the thesis' lumped force; shares the cached numbers of
    :func:`fem_section`.

    Returns
    -------
    list of ReproductionRow
        One row: the drive-axis FE pull-in voltage (level 0, lumped gap) [V].
    """
    dev = Device.thesis()
    _, pins = compare_geometries(default_variants(dev))
    p = pins["drive"]
    return [ReproductionRow(
        "Table 3.2 (3D FE cross-check)", "static pull-in V_P, 3D FE, lumped gap (level 0)",
        40.7649, float(p["fe_lumped_v"]), "V",
        "beam + elastic body as one 3D solid (beamgyro fem static); the difference is the "
        "level-0 discretisation error (V_P ∝ √k, level-0 frequencies ≈ 0.25 % high); the FE "
        "has no rotation (Ω = 18 °/s changes V_P by < 1e-6); with the local gap "
        f"{p['fe_local_v']:.6g} V")]


SECTIONS = [fem_section]
ROWS = [fem_rows]
