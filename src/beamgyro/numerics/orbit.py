"""The one periodic-orbit result: :class:`PeriodicOrbit`.

Shooting (:func:`beamgyro.shooting.periodic_orbit`, ``periodic_orbits``), attractor
classification in global dynamics (:func:`beamgyro.dynamics.find_attractors`) and the noise
analysis (the linear periodic steady state the stochastic simulation starts on,
:func:`beamgyro.noise.propagator.linear_steady_orbit`) all return this type.

Amplitude vocabulary (the same as the responses of :mod:`beamgyro.rom.response`): ``drive_max`` /
``drive_min`` are the extremes of w_c over the orbit, static part included (gap fractions);
``drive_amplitude`` is ``drive_max`` (the responses' name for it); ``drive_dynamic_amplitude``
is (max − min)/2. Likewise for the sense axis (v_c).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result

__all__ = ["PeriodicOrbit", "multiplier_pairs"]


def multiplier_pairs(mu: np.ndarray) -> list[list[float]]:
    """Floquet multipliers as JSON-ready [re, im] pairs.

    Parameters
    ----------
    mu : ndarray
        Complex Floquet multipliers.

    Returns
    -------
    list of list of float
        ``[[re, im], ...]`` in the order of ``mu``.
    """
    return [[float(np.real(m)), float(np.imag(m))] for m in np.asarray(mu)]


@dataclass(frozen=True, eq=False, repr=False)
class PeriodicOrbit(Result):
    """A periodic orbit of the forced gyroscope ROM.

    Attributes
    ----------
    state : (2n,) modal state x = (q, p, q̇, ṗ) at forcing phase 0 (the Poincaré section).
    center_state : (w_c, ẇ_c, v_c, v̇_c) at forcing phase 0 (gap fractions, nondimensional
        velocities).
    sigma_hz : detuning σ [Hz] from the effective drive frequency f_q.
    vac_v : AC drive amplitude V_AC [V].
    frequency_hz : forcing frequency f_q + σ [Hz].
    period : duration of one orbit period in nondimensional time t̂ (= period_multiple · T,
        T = 2π/Ω̂_e; t = κ t̂).
    period_multiple : number of forcing periods in one orbit period (1: the primary response).
    multipliers : Floquet multipliers (eigenvalues of the monodromy matrix), by modulus.
    monodromy : the monodromy matrix (None where it was not formed).
    stable : all abs(μ) < 1.
    t : (k,) nondimensional time over one orbit period.
    samples : (k, 4) body-centre samples (w_c, ẇ_c, v_c, v̇_c) at ``t``.
    drive_max, drive_min, sense_max, sense_min : extremes of w_c, v_c over the orbit [gap].
    outcome : "converged", "contact", "no-convergence" or "singular" (how it was found).
    success, message : as usual.
    n_iterations, residual_norm : Newton diagnostics (0 / NaN where no Newton ran).
    source : "shooting", "poincare" (refined Poincaré point of a long run) or "linear" (the
        periodic steady state of the linearisation).
    parameter : the continuation parameter of a generic forced system (NaN for the ROM, whose
        point is (σ, V_AC)).
    trajectory : (k, 2n) full state samples at ``t`` (None unless kept).

    For a generic :class:`~beamgyro.shooting.ForcedSystem` (:func:`beamgyro.shooting.shoot`)
    there are no body-centre coordinates: ``samples`` is empty, the extremes and σ, V_AC are
    NaN, and ``trajectory`` holds the orbit.
    """

    state: np.ndarray
    center_state: np.ndarray
    sigma_hz: float
    vac_v: float
    frequency_hz: float
    period: float
    multipliers: np.ndarray
    monodromy: np.ndarray | None
    stable: bool
    t: np.ndarray
    samples: np.ndarray
    drive_max: float
    drive_min: float
    sense_max: float
    sense_min: float
    outcome: str = "converged"
    success: bool = True
    message: str = ""
    n_iterations: int = 0
    residual_norm: float = math.nan
    period_multiple: int = 1
    source: str = "shooting"
    parameter: float = math.nan
    trajectory: np.ndarray | None = None

    @classmethod
    def generic(cls, state: np.ndarray, parameter: float, period: float,
                monodromy: np.ndarray | None, multipliers: np.ndarray, *, stable: bool,
                residual_norm: float, n_iterations: int, outcome: str, message: str,
                t: np.ndarray | None = None, trajectory: np.ndarray | None = None
                ) -> PeriodicOrbit:
        """An orbit of a generic forced system (no body-centre coordinates)."""
        nan = math.nan
        return cls(state=np.asarray(state, float), center_state=np.full(4, nan), sigma_hz=nan,
                   vac_v=nan, frequency_hz=nan, period=float(period), multipliers=multipliers,
                   monodromy=monodromy, stable=bool(stable),
                   t=np.zeros(0) if t is None else np.asarray(t, float),
                   samples=np.zeros((0, 4)), drive_max=nan, drive_min=nan, sense_max=nan,
                   sense_min=nan, outcome=outcome, success=outcome == "converged",
                   message=message, n_iterations=int(n_iterations),
                   residual_norm=float(residual_norm), source="shooting",
                   parameter=float(parameter), trajectory=trajectory)

    # -- derived quantities ------------------------------------------------------------------
    @property
    def drive(self) -> np.ndarray:
        """w_c(t̂) over the orbit [gap fraction]."""
        return self.samples[:, 0]

    @property
    def sense(self) -> np.ndarray:
        """v_c(t̂) over the orbit [gap fraction]."""
        return self.samples[:, 2]

    @property
    def poincare(self) -> np.ndarray:
        """Alias of ``center_state`` (the Poincaré point in body-centre coordinates)."""
        return self.center_state

    @property
    def orbit(self) -> np.ndarray:
        """Alias of ``samples``."""
        return self.samples

    @property
    def drive_amplitude(self) -> float:
        """max w_c over the orbit, static part included (the responses' amplitude) [gap]."""
        return self.drive_max

    @property
    def sense_amplitude(self) -> float:
        """max v_c over the orbit, static part included [gap]."""
        return self.sense_max

    @property
    def drive_dynamic_amplitude(self) -> float:
        """(max − min)/2 of w_c [gap fraction]."""
        return 0.5 * (self.drive_max - self.drive_min)

    @property
    def sense_dynamic_amplitude(self) -> float:
        """(max − min)/2 of v_c [gap fraction]."""
        return 0.5 * (self.sense_max - self.sense_min)

    @property
    def multipliers_abs_max(self) -> float:
        """Largest abs(μ) (NaN without multipliers)."""
        mu = np.asarray(self.multipliers)
        if not mu.size or not np.all(np.isfinite(mu)):
            return math.nan
        return float(np.max(np.abs(mu)))

    # -- output --------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON shape of one orbit of ``beamgyro orbit --json``."""
        return {
            "sigma_hz": self.sigma_hz, "vac_v": self.vac_v, "frequency_hz": self.frequency_hz,
            "stable": bool(self.stable), "multipliers": multiplier_pairs(self.multipliers),
            "multipliers_abs_max": self.multipliers_abs_max,
            "drive_max": self.drive_max, "drive_min": self.drive_min,
            "sense_max": self.sense_max, "sense_min": self.sense_min,
            "drive_amplitude": self.drive_amplitude, "sense_amplitude": self.sense_amplitude,
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
            "initial_center_state": self.center_state.tolist(),
            "period": self.period, "period_multiple": self.period_multiple,
            "t": self.t.tolist(), "drive": self.drive.tolist(), "sense": self.sense.tolist(),
            "outcome": self.outcome, "success": self.success, "message": self.message,
            "source": self.source,
        }

    def to_attractor_dict(self) -> dict[str, Any]:
        """JSON shape of an attractor in ``beamgyro simulate --json`` (no orbit samples)."""
        return {
            "poincare": self.center_state.tolist(), "period": self.period_multiple,
            "drive_amplitude": self.drive_amplitude, "sense_amplitude": self.sense_amplitude,
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
            "max_multiplier": self.multipliers_abs_max, "stable": bool(self.stable),
            "source": self.source, "sigma_hz": self.sigma_hz, "vac_v": self.vac_v,
        }

    def to_xarray(self) -> Any:
        """The orbit as an :class:`xarray.Dataset` (dimension ``t_hat``; units in ``attrs``)."""
        from beamgyro._core.serialize import PHASE, dataset, var

        mu = np.asarray(self.multipliers, dtype=complex)
        names = ("w_c", "w_c_dot", "v_c", "v_c_dot")
        data = {
            name: var("t_hat", self.samples[:, i], "1", f"body-centre {label} over the orbit "
                      "(gap fraction; velocities per unit t_hat)")
            for i, (name, label) in enumerate(zip(names, PHASE, strict=True))
        }
        data["state"] = var("state_index", self.state, "1",
                            "modal state (q, p, q_dot, p_dot) at forcing phase 0")
        data["multiplier_real"] = var("multiplier", mu.real, "1", "Floquet multiplier (real)")
        data["multiplier_imag"] = var("multiplier", mu.imag, "1", "Floquet multiplier (imag)")
        attrs = {
            "kind": "periodic orbit", "sigma_hz": self.sigma_hz, "vac_v": self.vac_v,
            "frequency_hz": self.frequency_hz, "period_t_hat": self.period,
            "period_multiple": int(self.period_multiple), "stable": bool(self.stable),
            "drive_max": self.drive_max, "drive_min": self.drive_min,
            "sense_max": self.sense_max, "sense_min": self.sense_min,
            "drive_dynamic_amplitude": self.drive_dynamic_amplitude,
            "sense_dynamic_amplitude": self.sense_dynamic_amplitude,
            "amplitude_units": "gap fraction", "outcome": self.outcome,
            "success": bool(self.success), "message": self.message, "source": self.source,
            "n_iterations": int(self.n_iterations), "residual_norm": self.residual_norm,
        }
        coords = {"t_hat": var("t_hat", self.t, "1", "nondimensional time t/kappa")}
        return dataset(data, coords, attrs)

    @classmethod
    def from_xarray(cls, ds: Any) -> PeriodicOrbit:
        """Rebuild an orbit saved by :meth:`to_xarray` (the monodromy is not saved)."""
        a = ds.attrs
        samples = np.column_stack([np.asarray(ds[k].values, float)
                                   for k in ("w_c", "w_c_dot", "v_c", "v_c_dot")])
        mu = np.asarray(ds["multiplier_real"].values) + 1j * np.asarray(
            ds["multiplier_imag"].values)
        centre = samples[0].copy() if samples.shape[0] else np.full(4, np.nan)
        return cls(
            state=np.asarray(ds["state"].values, float), center_state=centre,
            sigma_hz=float(a["sigma_hz"]), vac_v=float(a["vac_v"]),
            frequency_hz=float(a["frequency_hz"]), period=float(a["period_t_hat"]),
            multipliers=mu, monodromy=None, stable=bool(a["stable"]),
            t=np.asarray(ds["t_hat"].values, float), samples=samples,
            drive_max=float(a["drive_max"]), drive_min=float(a["drive_min"]),
            sense_max=float(a["sense_max"]), sense_min=float(a["sense_min"]),
            outcome=str(a["outcome"]), success=bool(a["success"]), message=str(a["message"]),
            n_iterations=int(a["n_iterations"]),
            residual_norm=float(a.get("residual_norm", math.nan)),
            period_multiple=int(a["period_multiple"]), source=str(a["source"]),
        )
