"""Convergence of the N-mode Galerkin model to the exact statics and frequencies.

Static pull-in and the fundamental DC-loaded frequency of the N-mode model
(:mod:`beamgyro.statics.galerkin`), N = 1..``n_max``, against the exact structure
(:mod:`beamgyro.structure`); Ritz theory makes both sequences decrease monotonically to the
exact values from above (docs/multimode.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import Device
from beamgyro.statics.deflection import pull_in
from beamgyro.statics.galerkin import (
    MODES_MAX,
    _compliance,
    _frequencies,
    check_modes,
    galerkin_rom,
)
from beamgyro.structure.equilibrium import pull_in_voltage
from beamgyro.structure.modes import natural_frequencies
from beamgyro.structure.validity import check_rate

__all__ = ["GalerkinConvergence", "galerkin_convergence"]


@dataclass(frozen=True, eq=False, repr=False)
class GalerkinConvergence(Result):
    """Static pull-in and fundamental frequency of the N-mode model against the exact ones.

    N = 1..n_max, both axes.

    Attributes
    ----------
    n_modes : (k,) assumed modes per axis.
    rate_deg_s : rotation rate Ω [deg/s] of the pull-in voltages.
    pull_in_v : {"drive", "sense"} -> (k,) N-mode static pull-in [V] at ``rate_deg_s``.
    exact_pull_in_v : {"drive", "sense"} -> exact static pull-in [V].
    frequency_hz : {"drive", "sense"} -> (k,) N-mode f₁ [Hz] at that axis' ``dc_voltage_v``.
    exact_frequency_hz : {"drive", "sense"} -> exact DC-loaded f₁ [Hz].
    dc_voltage_v : {"drive", "sense"} -> DC voltage [V] of the frequencies.
    monotone : True when every sequence decreases monotonically to (and stays above) the
        exact value (within 1e-12 relative: rounding).
    success, message : False (with the reason) when an axis has no equilibrium at its DC
        voltage.
    """

    n_modes: np.ndarray
    rate_deg_s: float
    pull_in_v: dict
    exact_pull_in_v: dict
    frequency_hz: dict
    exact_frequency_hz: dict
    dc_voltage_v: dict
    monotone: bool
    success: bool
    message: str

    def relative_error(self, quantity: str, axis: str) -> np.ndarray:
        """(N-mode − exact)/exact of ``quantity`` ("pull_in_v" or "frequency_hz")."""
        exact = getattr(self, f"exact_{quantity}")[axis]
        return np.asarray(getattr(self, quantity)[axis]) / exact - 1.0

    def to_dict(self) -> dict:
        """JSON-ready form."""
        out: dict = {"n_modes": [int(n) for n in self.n_modes], "rate_deg_s": self.rate_deg_s}
        for ax in ("drive", "sense"):
            out[ax] = {
                "pull_in_v": [float(v) for v in self.pull_in_v[ax]],
                "exact_pull_in_v": self.exact_pull_in_v[ax],
                "dc_voltage_v": self.dc_voltage_v[ax],
                "frequency_hz": [float(v) for v in self.frequency_hz[ax]],
                "exact_frequency_hz": self.exact_frequency_hz[ax],
            }
        return out | {"monotone": self.monotone, "success": self.success,
                      "message": self.message}

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset over ``n_modes`` and ``axis``."""
        from beamgyro._core.serialize import dataset, label, var

        axes = ["drive", "sense"]
        return dataset(
            {"pull_in_v": var(("axis", "n_modes"), [self.pull_in_v[a] for a in axes], "V",
                              "N-mode Galerkin static pull-in voltage"),
             "exact_pull_in_v": var("axis", [self.exact_pull_in_v[a] for a in axes], "V",
                                    "exact static pull-in voltage"),
             "frequency_hz": var(("axis", "n_modes"), [self.frequency_hz[a] for a in axes],
                                 "Hz", "N-mode DC-loaded fundamental frequency"),
             "exact_frequency_hz": var("axis", [self.exact_frequency_hz[a] for a in axes],
                                       "Hz", "exact DC-loaded fundamental frequency"),
             "dc_voltage_v": var("axis", [self.dc_voltage_v[a] for a in axes], "V",
                                 "DC voltage of the frequencies")},
            coords={"n_modes": var("n_modes", self.n_modes, "1", "assumed modes per axis"),
                    "axis": label("axis", axes, "axis")},
            attrs={"rate_deg_s": self.rate_deg_s, "monotone": self.monotone,
                   "success": self.success, "message": self.message})


def _monotone_from_above(values: np.ndarray, exact: float, rel: float = 1e-12) -> bool:
    v = np.asarray(values, float)
    tol = rel * abs(exact)
    return bool(np.all(v >= exact - tol) and np.all(np.diff(v) <= tol))


def galerkin_convergence(device: Device, n_max: int = MODES_MAX, *, rate_deg_s: float = 0.0
                         ) -> GalerkinConvergence:
    """Convergence of the N-mode model (N = 1..``n_max``) to the exact statics and frequencies.

    Pull-in at ``rate_deg_s``; frequencies at each axis' operating DC voltage of ``device``
    (zero rate), the exact ones from :func:`beamgyro.structure.modes.natural_frequencies`.

    Parameters
    ----------
    device : Device
        The device (operating DC voltages of both axes).
    n_max : int, optional
        Largest number of assumed modes per axis, 1 to :data:`MODES_MAX`.
    rate_deg_s : float, optional
        Rotation rate Ω [deg/s] of the static pull-in voltages.

    Returns
    -------
    GalerkinConvergence
        Pull-in and f₁ per N and axis, the exact values and the monotonicity check.
    """
    n_max = check_modes(n_max, "n_max")
    check_rate(device, rate_deg_s)
    ns = np.arange(1, n_max + 1)
    rom = galerkin_rom(device, n_max)  # the N < n_max models are its leading blocks
    rate_hat = rom.groups.rate_hat_from_deg_s(rate_deg_s)
    pis, epis, fs, efs, dcs = {}, {}, {}, {}, {}
    problems = []
    for ax in ("drive", "sense"):
        dc = float(getattr(device.operation, f"{ax}_dc"))
        dcs[ax] = dc
        epis[ax] = pull_in(device, ax, rate_deg_s, "exact").voltage_v
        beta = rom.groups.axis(ax).beta
        pis[ax] = np.array([pull_in_voltage(_compliance(rom, ax, int(n), rate_hat), beta)
                            for n in ns])
        ex = natural_frequencies(device, ax, 1, dc)
        efs[ax] = float(ex.frequencies_hz[0]) if ex.success else float("nan")
        fr = [_frequencies(rom, ax, int(n), dc, 1) for n in ns]
        fs[ax] = np.array([r.frequencies_hz[0] if r.success else np.nan for r in fr])
        if not ex.success or not all(r.success for r in fr):
            problems.append(f"{ax}: no equilibrium at {dc:g} V")
    mono = all(_monotone_from_above(pis[a], epis[a]) and _monotone_from_above(fs[a], efs[a])
               for a in ("drive", "sense"))
    msg = "; ".join(problems) if problems else (
        "ok" if mono else "a sequence is not monotone from above (see docs/multimode.md)")
    return GalerkinConvergence(ns, float(rate_deg_s), pis, epis, fs, efs, dcs, mono,
                               not problems, msg)
