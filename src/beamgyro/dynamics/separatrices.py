"""Separatrices: the homoclinic orbit of the conservative axis and the damped stable manifolds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import DeviceError
from beamgyro.dynamics.system import AxisOscillator, axis_oscillator
from beamgyro.numerics.roots import brentq
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.structure.groups import check_axis


# ---------------------------------------------------------------------------------------------
# separatrices
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False, repr=False)
class SeparatrixResult(Result):
    """Centre/focus, saddle and separatrix of one axis' unforced equation (Figs. 5.8-5.9).

    Attributes
    ----------
    axis, damped : inputs.
    center : (w_C, 0), stable static equilibrium (centre C undamped, focus F damped).
    saddle : (w_S, 0), unstable static equilibrium.
    left_turning_point : w_L < w_C where the homoclinic orbit crosses ẇ = 0 (undamped).
    max_velocity : largest ẇ_c on the homoclinic orbit (at w_C; undamped), or on the
        well-side stable-manifold branch before it returns past the saddle (damped).
    energy_saddle : E(w_S, 0) (the homoclinic orbit's energy).
    curve : (k, 2) closed homoclinic orbit [[w_c, ẇ_c], ...] (undamped), or the well-side
        branch of the saddle's stable manifold (damped, backward-integrated, ending where it
        leaves the window or reaches contact).
    branches : other separatrix branches, (k, 2) each: the saddle's outer stable and
        unstable manifolds (w_c > w_S towards contact; undamped), or the outer stable branch
        (damped).
    area : area enclosed by the homoclinic orbit in the (w_c, ẇ_c) plane (undamped).
    saddle_eigenvalues, center_eigenvalues : (2,) eigenvalues of the linearisation at the
        saddle (real, opposite signs) and at the centre/focus.
    oscillator : the axis equation used (:class:`AxisOscillator`).
    success, message : True, with the method used ("homoclinic orbit from the energy
        integral" or "stable manifold of the saddle by backward integration").
    """

    axis: str
    damped: bool
    center: tuple[float, float]
    saddle: tuple[float, float]
    left_turning_point: float
    max_velocity: float
    energy_saddle: float
    curve: np.ndarray
    branches: list[np.ndarray]
    area: float
    saddle_eigenvalues: np.ndarray
    center_eigenvalues: np.ndarray
    oscillator: AxisOscillator
    success: bool = True
    message: str = "ok"

    def to_dict(self) -> dict:
        """The ``beamgyro separatrix --json`` shape."""
        return {
            "axis": self.axis, "damped": self.damped,
            "center": list(self.center), "saddle": list(self.saddle),
            "left_turning_point": self.left_turning_point,
            "max_velocity": self.max_velocity, "energy_saddle": self.energy_saddle,
            "area": self.area, "curve": self.curve.tolist(),
            "branches": [b.tolist() for b in self.branches],
            "success": self.success, "message": self.message,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: ``curve`` along ``curve_point`` × ``phase`` (w_c, dw_c/dt_hat);
        the other branches concatenated along ``branch_point`` with a ``branch`` index; the
        eigenvalues as real and imaginary parts along ``eigenvalue``."""
        from beamgyro._core.serialize import dataset, label, var

        pieces = [np.asarray(b, dtype=float).reshape(-1, 2) for b in self.branches]
        pts = np.vstack(pieces) if pieces else np.zeros((0, 2))
        idx = np.concatenate([np.full(len(b), i) for i, b in enumerate(pieces)]).astype(int) \
            if pieces else np.zeros(0, int)
        se = np.asarray(self.saddle_eigenvalues, dtype=complex)
        ce = np.asarray(self.center_eigenvalues, dtype=complex)
        ph = ("curve_point", "phase")
        return dataset(
            {"curve": var(ph, np.asarray(self.curve, dtype=float).reshape(-1, 2), "1",
                          "separatrix (w_c gap fraction, dw_c/dt_hat nondimensional)"),
             "branches": var(("branch_point", "phase"), pts, "1", "other separatrix branches"),
             "center": var("phase", self.center, "1", "centre/focus (w_C, 0)"),
             "saddle": var("phase", self.saddle, "1", "saddle (w_S, 0)"),
             "left_turning_point": var((), self.left_turning_point, "1",
                                       "left turning point w_L of the homoclinic orbit"),
             "max_velocity": var((), self.max_velocity, "1",
                                 "largest dw_c/dt_hat on the separatrix (nondimensional)"),
             "energy_saddle": var((), self.energy_saddle, "1",
                                  "nondimensional energy at the saddle"),
             "area": var((), self.area, "1", "area enclosed by the homoclinic orbit"),
             "saddle_eigenvalues_real": var("eigenvalue", se.real, "1",
                                            "saddle linearisation eigenvalues, real part"),
             "saddle_eigenvalues_imag": var("eigenvalue", se.imag, "1",
                                            "saddle linearisation eigenvalues, imaginary part"),
             "center_eigenvalues_real": var("eigenvalue", ce.real, "1",
                                            "centre linearisation eigenvalues, real part"),
             "center_eigenvalues_imag": var("eigenvalue", ce.imag, "1",
                                            "centre linearisation eigenvalues, imaginary part"),
             },
            coords={"phase": label("phase", ("w_c", "dw_c/dt_hat"), "phase-plane component"),
                    "branch": var("branch_point", idx, "1", "branch index")},
            attrs={"axis": self.axis, "damped": self.damped, "success": self.success,
                   "message": self.message})


def _lin_eigs(osc: AxisOscillator, w: float) -> np.ndarray:
    a = np.array([[0.0, 1.0], [-osc.curvature(w) / osc.mass, -osc.damping / osc.mass]])
    return np.linalg.eigvals(a)


def separatrix(rom: ReducedOrderModel, axis: str = "drive", damped: bool = False,
               points: int = 400, velocity_limit: float | None = None) -> SeparatrixResult:
    """Saddle, centre and separatrix of the unforced ``axis`` equation (sense at rest).

    Undamped (``damped=False``, Fig. 5.8): the homoclinic orbit through the saddle S is the
    level set E(w_c, ẇ_c) = E(w_S, 0) of the exact energy, ẇ_c = ±sqrt(2 (E_S − U(w_c))/m) for
    w_L ≤ w_c ≤ w_S, sampled with cosine clustering at both ends (``points`` per half).

    Damped (Fig. 5.9): the basin boundary of the focus is the saddle's stable manifold, traced
    by integrating backward in time from S ± ε·(stable eigenvector) until contact or
    ``velocity_limit`` (default 3× the undamped separatrix velocity).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point.
    axis : {"drive", "sense"}, optional
        The axis.
    damped : bool, optional
        True: the damped equation (stable manifold of the saddle); False: the undamped one
        (homoclinic orbit).
    points : int, optional
        Samples per half of the homoclinic orbit and per outer branch (≥ 8).
    velocity_limit : float, optional
        Largest abs(ẇ_c) (nondimensional) of the traced branches (default 3× the undamped
        separatrix velocity).

    Returns
    -------
    SeparatrixResult
        Equilibria, separatrix curve and branches in the (w_c, ẇ_c) plane.

    Raises
    ------
    DeviceError
        When the axis has no static equilibrium (beyond static pull-in), or ``points < 8``.

    Examples
    --------
    The undamped drive separatrix of the thesis device (Fig. 5.8) is a level set of the
    energy:

    >>> from beamgyro.device import Device
    >>> from beamgyro.rom.build import rom_at
    >>> res = separatrix(rom_at(Device.thesis()))
    >>> round(res.center[0], 4), round(res.saddle[0], 4)
    (0.0105, 0.8928)
    >>> e = res.oscillator.energy(res.curve[:, 0], res.curve[:, 1])
    >>> bool(abs(e - res.energy_saddle).max() < 1e-12)
    True
    """
    axis = check_axis(axis)
    if points < 8:
        raise DeviceError(f"points = {points}: must be >= 8")
    from scipy.integrate import quad, solve_ivp  # on use: the import takes 0.25 s

    osc = axis_oscillator(rom, axis, damped=damped)
    eq = osc.equilibria()
    if len(eq) < 2:
        raise DeviceError(f"{axis} DC voltage = {osc.voltage:g} V: no static equilibrium "
                          "(at or beyond the single-mode static pull-in)")
    wc_, ws = float(eq[0]), float(eq[1])
    es = float(osc.potential(ws))
    # left turning point of the homoclinic orbit
    span = ws - wc_
    lo = wc_ - span
    while osc.potential(lo) < es:
        lo -= span
    wl = brentq(lambda w: osc.potential(w) - es, lo, wc_, xtol=1e-15)
    vmax = math.sqrt(2 * (es - osc.potential(wc_)) / osc.mass)
    area = 2 * quad(lambda w: math.sqrt(max(2 * (es - osc.potential(w)) / osc.mass, 0.0)),
                    wl, ws, limit=200)[0]
    vlim = 3 * vmax if velocity_limit is None else float(velocity_limit)
    s_eigs, c_eigs = _lin_eigs(osc, ws), _lin_eigs(osc, wc_)

    def level_velocity(w: np.ndarray) -> np.ndarray:
        return np.sqrt(np.maximum(2 * (es - osc.potential(w)) / osc.mass, 0.0))

    branches: list[np.ndarray] = []
    if not damped:
        s = 0.5 * (1 - np.cos(np.linspace(0, np.pi, points)))
        w = wl + (ws - wl) * s
        v = level_velocity(w)
        v[0] = v[-1] = 0.0
        curve = np.concatenate([np.column_stack([w, v]), np.column_stack([w[::-1], -v[::-1]])[1:]])
        # outer manifolds: E = E_S for w_S < w < 1, cut at the velocity limit
        wmax = 1 - (2 * osc.beta * osc.voltage**2 / (osc.mass * vlim**2))  # |ẇ| ≈ vlim there
        wmax = min(max(wmax, ws + 1e-6), 1 - 1e-9)
        w_out = ws + (wmax - ws) * (1 - np.cos(np.linspace(0, np.pi / 2, points)))
        v_out = level_velocity(w_out)
        branches = [np.column_stack([w_out, v_out]), np.column_stack([w_out, -v_out])]
        message = "homoclinic orbit from the energy integral"
    else:
        lam_s = float(np.min(s_eigs.real))
        vec = np.array([1.0, lam_s]) / math.hypot(1.0, lam_s)
        eps = 1e-7

        def stop(t: float, y: np.ndarray) -> float:
            return min(1 - 1e-4 - y[0], vlim - abs(y[1]))

        stop.terminal = True  # type: ignore[attr-defined]
        period = 2 * math.pi / math.sqrt(max(osc.curvature(wc_), 1e-300) / osc.mass)
        curves = []
        for sign in (-1.0, 1.0):
            y0 = np.array([ws, 0.0]) + sign * eps * vec
            sol = solve_ivp(osc.rhs, (0.0, -50 * period * max(1.0, osc.mass / max(
                osc.damping, 1e-300) / period / 50)), y0, method="DOP853", rtol=1e-10,
                atol=1e-13, events=stop, max_step=period / 40)
            curves.append(np.concatenate([[[ws, 0.0]], sol.y.T]))
        curve, outer = curves  # sign −1: the well-side branch (w < w_S)
        branches = [outer]
        inside = curve[curve[:, 0] < ws]
        vmax = float(np.max(np.abs(inside[:, 1]))) if len(inside) else float("nan")
        message = "stable manifold of the saddle by backward integration"
    return SeparatrixResult(
        axis=axis, damped=damped, center=(wc_, 0.0), saddle=(ws, 0.0),
        left_turning_point=float(wl), max_velocity=float(vmax), energy_saddle=es,
        curve=curve, branches=branches, area=float(area), saddle_eigenvalues=s_eigs,
        center_eigenvalues=c_eigs, oscillator=osc, success=True, message=message)


