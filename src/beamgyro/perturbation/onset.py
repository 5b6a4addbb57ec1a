"""Onset of multi-valuedness: the cusp of the slow flow's fold curve (thesis section 4.6).

The smallest V_AC at which the frequency response of the slow flow has folds, from the
discriminant of its normal-form polynomial (:meth:`~beamgyro.perturbation.modulation.SlowFlow.
steady_polynomial`), with the σ where it occurs and the largest single-valued drive amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.perturbation.modulation import SlowFlow
from beamgyro.perturbation.response import _physical, _positive_real_roots, default_sigma_range

__all__ = ["MultivaluednessOnset", "multivaluedness_onset", "onset_of_multivaluedness"]


@dataclass(frozen=True, eq=False, repr=False)
class MultivaluednessOnset(Result):
    """Onset of multi-valuedness (cusp of the fold curve) of the frequency-response.

    Attributes
    ----------
    vac_v : largest V_AC with a single-valued frequency-response [V].
    sigma_hz : detuning of the cusp [Hz].
    drive_amplitude, sense_amplitude : amplitudes there (max of w_c, v_c) [gap].
    drive_dynamic_amplitude : (max − min)/2 of w_c there [gap].
    success, message : outcome.
    """

    vac_v: float
    sigma_hz: float
    drive_amplitude: float
    sense_amplitude: float
    drive_dynamic_amplitude: float
    success: bool
    message: str

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return dict(self.__dict__)

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset (0-d variables; success and message in attrs)."""
        from beamgyro._core.serialize import scalar_dataset

        d = {k: v for k, v in self.to_dict().items() if k not in ("success", "message")}
        return scalar_dataset(d, {"vac_v": "V", "sigma_hz": "Hz", "drive_amplitude": "1",
                                  "sense_amplitude": "1", "drive_dynamic_amplitude": "1"},
                              attrs={"success": self.success, "message": self.message})


def multivaluedness_onset(rom: Any, sigma_hz: tuple[float, float] | None = None,
                          scan_points: int = 801, form: str = "taylor",
                          max_drive_amplitude: float = 2.0) -> MultivaluednessOnset:
    """Cusp of the frequency-response: the V_AC where the first pair of folds is born.

    A point of the frequency-response at V_AC is a fold iff Q'(r) = 0 there, with Q the
    steady-state polynomial (Q(r) = c V_AC², independent of V_AC otherwise). Scanning σ, the
    σ-interval where Q has two positive critical points is where folds exist; at its ends the
    critical points merge (the cusp), located by bisection in σ; V_AC = sqrt(Q(r*)/c) there.
    The window (default: :func:`default_sigma_range` at a large V_AC) must contain the cusp;
    critical points with a drive amplitude above ``max_drive_amplitude`` gaps are ignored.

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.
    sigma_hz : tuple of float, optional
        The σ window [Hz] searched.
    scan_points : int, optional
        Number of σ samples of the scan.
    form : {"taylor", "multiplied"}, optional
        Slow-flow derivation form.
    max_drive_amplitude : float, optional
        Critical points above this drive amplitude [gap] are ignored.

    Returns
    -------
    MultivaluednessOnset
        V_AC and σ of the cusp, and the amplitudes there.
    """
    sf = SlowFlow(rom, None, form)
    nf = sf.normal_form(1.0)
    h = abs(nf["lambda"][0].real)
    if sigma_hz is None:
        windows = [_resonance_window(sf, nf, h), default_sigma_range(sf, 4.0 * max(sf.vac, 0.1))]
    else:
        windows = [(float(sigma_hz[0]), float(sigma_hz[1]))]
    lo, hi = min(w[0] for w in windows), max(w[1] for w in windows)
    # fixed r-scale: the drive ρ at which the backbone detunes by one half-bandwidth
    K = abs((nf["nu"][0] / 4).imag)
    if K == 0:
        return MultivaluednessOnset(math.inf, math.nan, math.nan, math.nan, math.nan, True,
                                    "no nonlinearity: the response is single-valued at any V_AC")
    probe = sf.steady_polynomial(0.0, 1.0)
    if probe["variable"] == "rho_p":
        k2 = abs(nf["kappa"][1]) ** 2
        scale = k2 * (h / K) / max(abs(nf["lambda"][1]) ** 2, h**2)
    else:
        scale = h / K

    def crit(s_hz: float) -> tuple[list[float], Any]:
        sp_ = sf.steady_polynomial(s_hz, 1.0, scale=scale)
        Q = sp_["Q"]
        rs = [r for r in _positive_real_roots(Q.deriv(), 1e-9)
              if Q(r) > 0 and _physical(sf, sp_, r, max_drive_amplitude)]
        return rs, sp_

    candidates = []
    for w_lo, w_hi in windows:
        candidates += _cusps(crit, sf, np.linspace(w_lo, w_hi, scan_points))
    if not candidates:
        return MultivaluednessOnset(math.nan, math.nan, math.nan, math.nan, math.nan, False,
                                    f"no cusp in sigma = [{lo:.6g}, {hi:.6g}] Hz; widen the "
                                    "window")
    vc, s_c, r_c = min(candidates)
    sp_ = sf.steady_polynomial(s_c, vc, scale=scale)
    u = sp_["state"](r_c)
    amp = sf.amplitudes(u[None, :])
    return MultivaluednessOnset(vc, s_c, float(amp["drive_amplitude"][0]),
                                float(amp["sense_amplitude"][0]),
                                float(amp["drive_dynamic_amplitude"][0]), True, "ok")


def _resonance_window(sf: SlowFlow, nf: dict, h: float) -> tuple[float, float]:
    """σ window [Hz] of the cusp: the linear resonances ± the Coriolis split ± 8 bandwidths.

    The cusp of a Duffing-type normal form lies √3 half-bandwidths from the linear resonance
    (Nayfeh & Mook, Nonlinear Oscillations, §4.1), whatever the Q; a window scaled by the
    bandwidth finds it at Q = 10,000 where one scaled by a large V_AC's backbone (the
    second window) has samples more than a bandwidth apart.
    """
    hz = sf.rom.groups.hz_from_nondim(1.0)
    split = math.sqrt(abs(nf["kappa"][0] * nf["kappa"][1])) * hz
    bw = 2 * h * hz
    d = sf.detuning_hz
    return (float(min(d[0], d[1]) - split - 8 * bw), float(max(d[0], d[1]) + split + 8 * bw))


def _cusps(crit: Any, sf: SlowFlow, grid: np.ndarray) -> list[tuple[float, float, float]]:
    """(V_AC, σ, r) of each σ of ``grid`` where a pair of critical points is born or merges.

    Every change of the number of critical points between two samples is a cusp: a pair of
    folds is born there. Counting only "two or more" (as before issue 22) missed the cusp of
    the physical pair while an unphysical pair at large amplitude was present (the Q = 10,000
    test device: onset 45 V reported for 0.2 mV).
    """
    counts = [len(crit(float(s))[0]) for s in grid]
    candidates = []
    for k in range(len(grid) - 1):
        if counts[k] != counts[k + 1]:
            a, b = float(grid[k]), float(grid[k + 1])
            inside_a = counts[k] > counts[k + 1]
            n_a = counts[k]
            for _ in range(60):
                m = 0.5 * (a + b)
                if len(crit(m)[0]) == n_a:
                    a = m
                else:
                    b = m
            s_in = a if inside_a else b
            rs, sp_ = crit(s_in)
            if len(rs) < 2:
                continue
            # the merging pair: the two critical points closest on a log scale
            pairs = sorted((math.log(rs[i + 1] / rs[i]), i) for i in range(len(rs) - 1))
            i = pairs[0][1]
            r_c = 0.5 * (rs[i] + rs[i + 1])
            vc = math.sqrt(sp_["Q"](r_c) / sp_["rhs_per_volt2"])
            candidates.append((vc, s_in, r_c))
    return candidates


def onset_of_multivaluedness(rom: Any, **options: Any) -> float:
    """Largest V_AC [V] with a single-valued frequency-response (thesis §4.6: 0.43 V).

    See :func:`multivaluedness_onset` (options: ``sigma_hz``, ``scan_points``, ``form``).

    Parameters
    ----------
    rom : ReducedOrderModel
        A model with one mode per axis.
    **options
        Options of :func:`multivaluedness_onset`.

    Returns
    -------
    float
        V_AC [V] of the cusp.
    """
    return multivaluedness_onset(rom, **options).vac_v
