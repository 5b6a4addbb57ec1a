"""CLI of the 3D finite-element cross-check: ``beamgyro fem modes`` and ``beamgyro fem static``.

A typer sub-app (``beamgyro fem ...``) registered on :data:`beamgyro.cli.common.app`.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

import typer

from beamgyro.cli.common import (
    AxisChoice,
    DeviceOpt,
    JsonOpt,
    PlotOpt,
    SaveOpt,
    app,
    check_limit,
    friendly_errors,
    load_device,
    print_table,
)
from beamgyro.cli.finish import finish, progress
from beamgyro.device import DeviceError

HELP_PANEL = "Model fidelity"

fem_app = typer.Typer(no_args_is_help=True,
                      help="3D finite-element cross-check of the 1D model (scikit-fem).")
app.add_typer(fem_app, name="fem", rich_help_panel=HELP_PANEL)


class ElementChoice(StrEnum):
    hex2 = "hex2"
    tet2 = "tet2"


class MaterialChoice(StrEnum):
    isotropic = "isotropic"
    silicon_110 = "silicon-110"


class GapChoice(StrEnum):
    local = "local"
    lumped = "lumped"


RefineOpt = Annotated[int | None, typer.Option(
    "--refine", metavar="LEVEL", help="Mesh refinement level (0 to 3; default 1): each level "
    "halves every cell edge.")]
ElementsOpt = Annotated[int | None, typer.Option(
    "--elements", metavar="N", help="Cells along the beam at level 0 instead of the default "
    "size rule (1 to 2000).")]
ElementTypeOpt = Annotated[ElementChoice, typer.Option(
    "--element-type", help="hex2 (27-node hexahedra) or tet2 (10-node tetrahedra).")]
MaterialOpt = Annotated[MaterialChoice, typer.Option(
    "--material", help="isotropic (the device's E, --poisson) or silicon-110 (cubic silicon, "
    "beam along <110>).")]
PoissonOpt = Annotated[float, typer.Option(
    "--poisson", help="Poisson ratio of the isotropic material.")]
BodyFactorOpt = Annotated[float, typer.Option(
    "--body-stiffness", help="Stiffness factor of the body's cells (1: same material; 1000: "
    "nearly rigid, the 1D model's assumption).")]


def _options(refine: int | None, elements: int | None, element_type: ElementChoice,
             material: MaterialChoice, poisson: float, body_stiffness: float,
             command: str) -> tuple[Any, Any]:
    from beamgyro.fem.elasticity import MaterialOptions
    from beamgyro.fem.mesh import MeshOptions

    check_limit(f"fem {command}", "--refine", refine)
    check_limit(f"fem {command}", "--elements", elements)
    mesh = MeshOptions(level=1 if refine is None else refine, element=element_type.value,
                       beam_elements=elements)
    mat = MaterialOptions(material.value, poisson, body_stiffness)
    return mesh, mat


@fem_app.command("modes")
@friendly_errors
def modes_cmd(
    refine: RefineOpt = None,
    elements: ElementsOpt = None,
    element_type: ElementTypeOpt = ElementChoice.hex2,
    count: Annotated[int, typer.Option(help="Modes computed (2 to 30).")] = 8,
    study: Annotated[bool, typer.Option(
        "--study", help="Refinement estimate from three levels (observed order) instead of "
        "two (assumed order).")] = False,
    material: MaterialOpt = MaterialChoice.isotropic,
    poisson: PoissonOpt = 0.22,
    body_stiffness: BodyFactorOpt = 1.0,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
    plot: PlotOpt = None,
) -> None:
    """FE natural frequencies of beam + body as one solid, classified; with a mesh-refinement
    error estimate and the 1D exact model's frequencies for comparison.

    JSON: drive_frequency_hz, sense_frequency_hz (first bending mode of each axis), modes (the
    other modes: index, type, order, frequency_hz, fractions), dofs, element, refinement, ...
    """
    from beamgyro.fem.modal import ModalOptions
    from beamgyro.fem.refine import modes_with_estimate

    check_limit("fem modes", "--count", count)
    mesh, mat = _options(refine, elements, element_type, material, poisson, body_stiffness,
                         "modes")
    dev = load_device(device)
    with progress("fem modes", quiet=as_json) as cb:
        res = modes_with_estimate(dev, ModalOptions(mesh, mat, count), study=study,
                                  progress=cb)

    def figure():
        from beamgyro.plots import fem_mode_shapes

        return fem_mode_shapes(res)

    def table() -> None:
        d = res.to_dict()
        ref = d["refinement"]
        print_table("FE modes", {
            "drive f1 [Hz]": d["drive_frequency_hz"], "sense f1 [Hz]": d["sense_frequency_hz"],
            "1D exact drive / sense [Hz]": [d["exact_1d_drive_hz"], d["exact_1d_sense_hz"]],
            "FE - 1D drive / sense [%]": [100 * d["relative_difference_drive"],
                                         100 * d["relative_difference_sense"]],
            "discretisation error drive / sense [Hz]": [ref["drive_error_hz"],
                                                        ref["sense_error_hz"]],
            "other modes": ", ".join(f"{m['type']} {m['frequency_hz']:.6g} Hz"
                                     for m in d["modes"]),
            "DOF / cells / element": f"{d['dofs']} / {d['cells']} / {d['element']}",
            "message": d["message"]})

    finish(res, as_json=as_json, save=save, plot=plot, figure=figure, table=table)


@fem_app.command("static")
@friendly_errors
def static_cmd(
    dc: Annotated[float, typer.Option(help="DC voltage [V] of the axis' electrode.")],
    axis: Annotated[AxisChoice, typer.Option(help="drive (z) or sense (y).")] =
    AxisChoice.drive,
    refine: RefineOpt = None,
    elements: ElementsOpt = None,
    element_type: ElementTypeOpt = ElementChoice.hex2,
    gap: Annotated[GapChoice, typer.Option(
        help="local (the face's own gap at each point) or lumped (the patch-mean gap, as "
        "the 1D model).")] = GapChoice.local,
    pull_in: Annotated[bool, typer.Option(
        "--pull-in/--no-pull-in", help="Also locate the static pull-in (displacement "
        "control).")] = True,
    material: MaterialOpt = MaterialChoice.isotropic,
    poisson: PoissonOpt = 0.22,
    body_stiffness: BodyFactorOpt = 1.0,
    device: DeviceOpt = None,
    as_json: JsonOpt = False,
    save: SaveOpt = None,
) -> None:
    """FE static deflection under the electrostatic pressure on the electrode face (gap
    fractions at the body centre and on the electrode) and the static pull-in voltage.

    Beyond pull-in there is no equilibrium: outcome "contact", success false, exit 1.
    """
    from beamgyro.device import check_number
    from beamgyro.fem.static import FemStaticOptions, fem_static

    volts = check_number("--dc", dc, nonnegative=True, high=1e4)
    mesh, mat = _options(refine, elements, element_type, material, poisson, body_stiffness,
                         "static")
    dev = load_device(device)
    opts = FemStaticOptions(mesh, mat, gap.value, pull_in=pull_in)
    with progress("fem static", quiet=as_json) as cb:
        res = fem_static(dev, axis.value, volts, opts, progress=cb)
    finish(res, as_json=as_json, save=save, table=f"FE static ({axis.value})")


__all__ = ["DeviceError", "fem_app"]
