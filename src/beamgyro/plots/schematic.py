"""Figure of the structure: the beam, the end body, the electrodes and the axes (to scale)."""

from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, Rectangle

from beamgyro.device import Device

__all__ = ["structure"]

_UM = 1e6


def _view(ax, device: Device, lateral: str, gap_scale: float) -> None:
    """One view of the structure: ``lateral`` is ``"y"`` (top view, sense) or ``"z"`` (side)."""
    beam, el = device.beam, device.electrodes
    body = device.body
    L = beam.length * _UM
    half_beam = (beam.width if lateral == "y" else beam.thickness) * _UM / 2
    ax.add_patch(Rectangle((-0.04 * L, -3 * half_beam), 0.04 * L, 6 * half_beam, hatch="////",
                           fill=False, lw=0.8, label="clamp"))
    ax.add_patch(Rectangle((0.0, -half_beam), L, 2 * half_beam, color="0.55", label="beam"))
    top = half_beam
    if body is not None:
        lb = body.length * _UM
        half_body = (body.width if lateral == "y" else body.thickness) * _UM / 2
        ax.add_patch(Rectangle((L, -half_body), lb, 2 * half_body, color="0.25",
                               label="rigid body"))
        top = half_body
        centre = L + lb / 2
        ax.plot([centre], [0.0], "w+", ms=9, mew=1.5)
        ax.annotate("centre of mass", (centre, 0.0), xytext=(centre - 0.45 * L, -2.2 * top),
                    arrowprops={"arrowstyle": "->", "lw": 0.8}, fontsize=8)
    else:
        centre = L
    gap = (el.sense_gap if lateral == "y" else el.drive_gap) * _UM * gap_scale
    le = el.dimension("sense" if lateral == "y" else "drive", "length") * _UM
    thick = 0.25 * max(top, 1.0)
    ax.add_patch(Rectangle((centre - le / 2, top + gap), le, thick, color="tab:orange",
                           label="sense electrode" if lateral == "y" else "drive electrode"))
    axis_name = "sense (v, y)" if lateral == "y" else "drive (w, z)"
    ax.add_patch(FancyArrowPatch((0.15 * L, 0.0), (0.15 * L, 2.2 * top), arrowstyle="->",
                                 mutation_scale=10, lw=1.0))
    ax.text(0.15 * L, 2.35 * top, axis_name, ha="center", fontsize=8)
    ax.add_patch(FancyArrowPatch((0.0, -1.6 * top), (0.35 * L, -1.6 * top), arrowstyle="->",
                                 mutation_scale=10, lw=1.0))
    ax.text(0.36 * L, -1.6 * top, "x (beam axis, Ω)", va="center", fontsize=8)
    ax.set_xlim(-0.08 * L, 1.1 * (centre + le / 2))
    ax.set_ylim(-2.8 * top, 1.15 * max(3.0 * top, top + gap + thick))
    ax.set_xlabel("x [µm]")
    ax.set_ylabel(f"{lateral} [µm]")
    ax.set_aspect("auto")


def structure(device: Device, gap_scale: float = 10.0) -> Figure:
    """Top (x-y, sense) and side (x-z, drive) views of the beam - rigid body structure.

    Parameters
    ----------
    device : Device
        The device; lengths are drawn in µm to scale, except the electrode gaps.
    gap_scale : float, optional
        Factor by which the electrode gaps are enlarged so that they are visible.

    Returns
    -------
    matplotlib.figure.Figure
        The figure with two panels. The base rotation Ω is about the beam axis x; the drive
        motion w is along z (beam thickness b), the sense motion v along y (beam width a).
    """
    if not isinstance(device, Device):
        raise TypeError(f"device must be a Device, not {type(device).__name__}")
    fig, axs = plt.subplots(2, 1, figsize=(7.0, 5.6))
    for ax, lateral, title in zip(axs, ("y", "z"), ("top view (sense axis)",
                                                     "side view (drive axis)"), strict=True):
        _view(ax, device, lateral, gap_scale)
        ax.set_title(title, fontsize=9)
    axs[0].legend(loc="upper center", fontsize=7, ncols=2)
    fig.suptitle(f"{device.name}: lengths to scale, gaps ×{gap_scale:g}", fontsize=10)
    fig.tight_layout()
    return fig
