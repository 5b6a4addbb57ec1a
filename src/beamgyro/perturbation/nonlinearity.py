"""Effective nonlinearity τ of the drive backbone (eq. 4.52) and its dependence on the DC voltage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from beamgyro.device import DeviceError

if TYPE_CHECKING:  # pragma: no cover

    pass

__all__ = ["NonlinearityCurve", "effective_nonlinearity", "effective_nonlinearity_curve",
           "printed_effective_nonlinearity"]

from beamgyro._core.result import Result
from beamgyro.perturbation.derivation import Form
from beamgyro.perturbation.modulation import SlowFlow, _rom_parameters


def effective_nonlinearity(rom: Any, normalization: str = "modal", form: Form = "taylor"
                           ) -> float:
    """Effective nonlinearity τ of the drive (eq. 4.52), dimensionless.

    ``normalization="modal"``: τ of ω_NL = ω_q + τ a_q²/ω_q with a_q the amplitude of the ROM's
    modal coordinate q in nondimensional time (the thesis' quantity; depends on the mode
    normalisation). ``"gap"``: κ_gap = τ/(γ² ω_q²), ω_NL/ω_q = 1 + κ_gap a_w², a_w the amplitude
    of the body centre [gap fraction] (normalisation-free). Negative = softening.

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.
    normalization : {"modal", "gap"}, optional
        Which form (see above).
    form : {"taylor", "multiplied"}, optional
        Slow-flow derivation form.

    Returns
    -------
    float
        τ (or κ_gap).
    """
    sf = SlowFlow(rom, 0.0, form)
    tau = sf.tau()
    if normalization == "modal":
        return tau
    if normalization == "gap":
        w2 = (sf.omega_ref + sf.values["delta_q"]) ** 2
        return tau / (sf.gamma[0] ** 2 * w2)
    raise DeviceError(f"normalization = {normalization!r}: must be 'modal' or 'gap'")


def printed_effective_nonlinearity(rom: Any) -> float:
    """Effective nonlinearity τ by the printed thesis eqs. 4.6, 4.24, 4.25, 4.52 (our ROM numbers).

    The thesis' coefficients are mapped as Γ''/γ₁₁ → k/m (the static stiffness that balances
    the electrostatic force, k = f_el(q_s)/q_s), γ₁,₅ → γ, q_s → q̄. Used to check 4.52
    against our derivation (docs/errata_perturbation.md).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.

    Returns
    -------
    float
        τ by the printed formulas.
    """
    vals, _ = _rom_parameters(rom)
    g, qs, m = vals["gam_q"], vals["s_q"], vals["m_q"]
    kpm = vals["P_q"] / qs / m if qs != 0 else vals["k_q"] / m
    d2 = (g * qs - 1) ** 2
    Q1, Q2 = -2 * g / d2, g**2 / d2
    Q12, Q13 = -2 * g * kpm / d2, g**2 * kpm / d2
    w2 = kpm * (3 * g * qs - 1) / (g * qs - 1)
    G1 = (-2 * Q2 * qs * w2 + 3 * Q13 * qs - Q1 * w2 + Q12) / (3 * w2)
    G2 = (2 * Q2 * qs * w2 - 3 * Q13 * qs + Q1 * w2 - Q12) / w2
    return (0.25 * (G1 + 2 * G2) * (3 * Q13 * qs + Q12) + 3 / 8 * Q13
            - w2 / 8 * ((5 * G1 + 2 * G2) * (2 * Q2 * qs + Q1) + 3 * Q2))


@dataclass(frozen=True, eq=False, repr=False)
class NonlinearityCurve(Result):
    """Effective nonlinearity τ vs drive DC voltage (Fig. 4.1 kind).

    Attributes
    ----------
    voltage_v : drive DC voltages [V].
    tau : τ (eq. 4.52, modal normalisation).
    kappa_gap : the normalisation-free form κ_gap = τ/(γ² ω_q²).
    frequency_hz : effective drive frequency at each voltage [Hz].
    pull_in_v : single-mode static pull-in voltage [V].
    """

    voltage_v: np.ndarray
    tau: np.ndarray
    kappa_gap: np.ndarray
    frequency_hz: np.ndarray
    pull_in_v: float

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self.__dict__.items()}

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset along ``voltage_v``."""
        from beamgyro._core.serialize import dataset, var

        v = "voltage_v"
        return dataset(
            {"tau": var(v, self.tau, "1", "effective nonlinearity tau (eq. 4.52)"),
             "kappa_gap": var(v, self.kappa_gap, "1", "normalisation-free tau"),
             "frequency_hz": var(v, self.frequency_hz, "Hz", "effective drive frequency"),
             "pull_in_v": var((), self.pull_in_v, "V", "single-mode static pull-in voltage")},
            coords={v: var(v, self.voltage_v, "V", "drive DC voltage")})


def effective_nonlinearity_curve(rom: Any, points: int = 60, v_max_fraction: float = 0.999
                                 ) -> NonlinearityCurve:
    """Effective nonlinearity τ (eq. 4.52) of the drive vs DC voltage up to pull-in (Fig. 4.1).

    The single-mode static pull-in (the ROM's own) bounds the range; samples cluster near it
    where τ diverges (ω_q → 0).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis (its geometry; the DC voltage is varied).
    points : int, optional
        Number of voltage samples.
    v_max_fraction : float, optional
        Largest voltage as a fraction of the single-mode pull-in.

    Returns
    -------
    NonlinearityCurve
        τ, κ_gap and the drive frequency per voltage.
    """
    from beamgyro.statics import pull_in

    vp = pull_in(rom.device, "drive", method="single-mode", groups=rom.groups,
                 rate_rad_s=rom.device.operation.rotation_rate).voltage_v
    s = np.linspace(0.0, 1.0, points)
    volts = vp * v_max_fraction * (1.0 - (1.0 - s) ** 2)
    taus, kap, freq = [], [], []
    for v in volts:
        try:
            # check=False on purpose: the curve spans the single-mode model's own range, up to
            # its static pull-in, which lies above the exact structure's (the validity
            # check's bound): thesis Fig. 4.1 plots τ of the ROM up to the ROM's pull-in
            r = rom.with_operation(drive_dc=float(v), check=False)
            sf = SlowFlow(r, 0.0)
            t = sf.tau()
            taus.append(t)
            kap.append(t / (sf.gamma[0] ** 2 * (sf.omega_ref + sf.values["delta_q"]) ** 2))
            freq.append(sf.frequency_hz)
        except DeviceError:
            taus.append(math.nan)
            kap.append(math.nan)
            freq.append(math.nan)
    return NonlinearityCurve(volts, np.array(taus), np.array(kap), np.array(freq), vp)
