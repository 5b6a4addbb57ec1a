"""Frequency- and force-response figures (thesis Figs. 4.2–4.8, 5.x), any method, overlaid.

Each figure has a drive (w_c) and a sense (v_c) panel. Stable branches are solid, unstable
dashed; when perturbation and shooting results are overlaid, shooting is drawn as lines and
perturbation as open circles (filled: stable), as in the thesis' comparison figures. With a
``device``, the horizontal lines the thesis draws are added: the physical limit (solid red,
:func:`beamgyro.statics.contact_limit`) and the static saddle (dash-dotted: the unstable static
centre deflection at the DC voltage of the axis, ``static_deflection(...)
.unstable_center_deflection``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from beamgyro.rom.response import ResponseResult

__all__ = ["force_response", "frequency_response", "response_curves"]

_COLORS = plt.rcParams["axes.prop_cycle"].by_key().get(
    "color", ["C0", "C1", "C2", "C3", "C4", "C5"])
#: switched branches (branch switching): one colour per period multiple
_PERIOD_COLORS = {2: "tab:orange", 4: "tab:green", 8: "tab:purple"}


def _as_mapping(results: Any) -> dict[str, ResponseResult]:
    if isinstance(results, ResponseResult):
        return {results.method: results}
    if isinstance(results, Mapping):
        return dict(results)
    seq = list(results)
    return {f"{r.method} {i + 1}": r for i, r in enumerate(seq)}


def _segments(mask: np.ndarray) -> list[slice]:
    """Runs of equal values in a boolean array, overlapping by one point."""
    out, start = [], 0
    for k in range(1, len(mask) + 1):
        if k == len(mask) or mask[k] != mask[start]:
            out.append(slice(start, min(k + 1, len(mask))))
            start = k
    return out


def _limit_lines(ax: Any, device: Any, axis: str, ymax: float) -> None:
    """Physical-limit and static-saddle lines; noted in the corner when far off scale."""
    from beamgyro.statics import contact_limit, static_deflection

    cl = contact_limit(device, axis).center_deflection
    volts = device.operation.drive_dc if axis == "drive" else device.operation.sense_dc
    saddle = static_deflection(device, axis, volts).unstable_center_deflection
    lines = [(cl, dict(color="red", lw=1.2, ls="-"), "physical limit"),
             (saddle, dict(color="k", lw=1.0, ls="-."), f"static saddle ({volts:g} V)")]
    off = []
    for val, kw, lab in lines:
        if not np.isfinite(val):
            continue
        if ymax >= 0.2 * val:
            ax.axhline(val, label=f"{lab} = {val:.3g}", **kw)
        else:
            off.append(f"{lab} = {val:.3g}")
    if off:
        ax.text(0.02, 0.97, "off scale: " + "; ".join(off), transform=ax.transAxes,
                fontsize=6, va="top")


def response_curves(
    results: ResponseResult | Sequence[ResponseResult] | Mapping[str, ResponseResult],
    device: Any = None,
    dynamic: bool = False,
    title: str | None = None,
    markers: Mapping[str, str] | None = None,
    ylim: tuple[float, float] | None = None,
) -> Figure:
    """Drive and sense response vs σ [Hz] or V_AC [V] for one or several results.

    Parameters
    ----------
    results : ResponseResult, sequence or mapping of str to ResponseResult
        One result, several, or ``{label: result}`` (e.g. one per V_AC or Q).
    device : Device, optional
        The device for the physical-limit and static-saddle lines (None: no lines).
    dynamic : bool, optional
        Plot (max − min)/2 instead of the maximum deflection (static part included).
    title : str, optional
        Title of the figure.
    markers : mapping of str to {"line", "circles"}, optional
        Style per label; default: circles for perturbation results when shooting results are
        also present, else lines.
    ylim : tuple of float, optional
        The y range of both panels (default: automatic, clipped at 1.05 gap).

    Returns
    -------
    matplotlib.figure.Figure
        The figure: drive panel left, sense panel right.
    """
    res = _as_mapping(results)
    methods = {r.method for r in res.values()}
    fig, axs = plt.subplots(1, 2, figsize=(10.5, 4.0))
    pname = None
    for k, (label, r) in enumerate(res.items()):
        color = _COLORS[k % len(_COLORS)]
        style = (markers or {}).get(label)
        if style is None:
            style = "circles" if (r.method == "perturbation" and len(methods) > 1) else "line"
        labeled = False
        switched: set[int] = set()
        for b in r.branches:
            pname = b.parameter_name
            for ax, name in zip(axs, ("drive", "sense"), strict=True):
                y = getattr(b, f"{name}_dynamic_amplitude" if dynamic else f"{name}_amplitude")
                for seg in _segments(np.asarray(b.stable, bool)):
                    stable = bool(b.stable[seg.start])
                    lab = None
                    if not labeled and name == "drive" and stable:
                        lab, labeled = label, True
                    if style == "circles":
                        every = max(1, (seg.stop - seg.start) // 25)
                        ax.plot(b.parameter[seg][::every], y[seg][::every], "o", ms=4,
                                mfc=color if stable else "none", mec=color, ls="none",
                                label=lab)
                    elif b.period_multiple != 1:  # switched branch: its own colour, thinner
                        plab = None
                        if name == "drive" and b.period_multiple not in switched:
                            switched.add(b.period_multiple)
                            plab = f"{label}: period {b.period_multiple}T" if label else \
                                f"period {b.period_multiple}T"
                        ax.plot(b.parameter[seg], y[seg], "-" if stable else ":",
                                color=_PERIOD_COLORS.get(b.period_multiple, "tab:purple"),
                                lw=1.1, label=plab)
                    else:
                        ax.plot(b.parameter[seg], y[seg], "-" if stable else "--", color=color,
                                lw=1.4, label=lab)
        for f in r.folds:
            axs[0].plot(f.parameter, f.drive_amplitude, "x", color=color, ms=6)
            axs[1].plot(f.parameter, f.sense_amplitude, "x", color=color, ms=6)
        for sp in r.special_points:  # period-doublings / branch points where branches meet
            if sp.kind in ("period-doubling", "branch-point") and switched:
                axs[0].plot(sp.parameter, sp.drive_amplitude, "D", color="k", ms=4, mfc="none")
    xlabel = "detuning σ [Hz]" if pname != "vac_v" else "AC voltage V_AC [V]"
    for ax, name in zip(axs, ("drive", "sense"), strict=True):
        if device is not None and not dynamic:
            ymax = max((float(np.nanmax(getattr(b, f"{name}_amplitude"))) for r in res.values()
                        for b in r.branches if len(b.parameter)), default=0.0)
            _limit_lines(ax, device, name, ymax)
        ax.set_xlabel(xlabel)
        sym = "w_c" if name == "drive" else "v_c"
        ax.set_ylabel(f"{'(max − min)/2 of ' if dynamic else 'max '}{sym} [gap fraction]")
        ax.set_title(f"{name} response")
        ax.grid(alpha=0.3)
        if ylim is not None:
            ax.set_ylim(*ylim)
        else:
            lo, hi = ax.get_ylim()
            ax.set_ylim(max(lo, 0.0), min(hi, 1.05))
    axs[0].legend(fontsize=7, loc="best")
    handles, labels = axs[1].get_legend_handles_labels()
    if handles:
        axs[1].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def frequency_response(results: Any, device: Any = None, **kwargs: Any) -> Figure:
    """Frequency-response figure (σ on the x axis); see :func:`response_curves`.

    Parameters
    ----------
    results : ResponseResult, sequence or mapping
        As for :func:`response_curves`.
    device : Device, optional
        As for :func:`response_curves`.
    **kwargs
        Further options of :func:`response_curves`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    return response_curves(results, device, **kwargs)


def force_response(results: Any, device: Any = None, **kwargs: Any) -> Figure:
    """Force-response figure (V_AC on the x axis); see :func:`response_curves`.

    Parameters
    ----------
    results : ResponseResult, sequence or mapping
        As for :func:`response_curves`.
    device : Device, optional
        As for :func:`response_curves`.
    **kwargs
        Further options of :func:`response_curves`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    return response_curves(results, device, **kwargs)
