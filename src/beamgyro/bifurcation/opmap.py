"""The operating map: where in the (σ, V_AC) plane the gyroscope can be driven safely.

Every grid point is labelled from *all* steady states of the slow flow there (the roots of the
normal-form polynomial, :meth:`~beamgyro.perturbation.modulation.SlowFlow.steady_candidates`,
each classified by the eigenvalues of eq. 4.51) and the physical contact limit of the drive
(:func:`beamgyro.statics.contact_limit`: the body strikes the electrode):

=================  =========================================================================
``single-valued``  one stable response, below contact (outside the fold locus)
``bistable``       two stable responses below contact (inside the fold locus: jumps)
``escape``         a safe stable response coexists with a stable one beyond contact (inside
                   the fold locus where the upper fold lies beyond contact): a disturbance
                   or a frequency sweep can end in dynamic pull-in
``pull-in``        no stable response below contact: no bounded safe attractor
=================  =========================================================================

The fold loci (:func:`~.folds.fold_locus`, perturbation and optionally shooting) are the
boundaries of the multi-valued regions and are returned with their cusps. On a COARSE
sub-grid the basin of attraction (:func:`beamgyro.dynamics.basin`, full ROM, small grid and
few cycles) gives the integrity measure of the safe (smallest) attractor, drawn as contours.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro._core.serialize import jsonable
from beamgyro.bifurcation.fold_loci import FoldLocusResult, fold_locus
from beamgyro.device import DeviceError, check_number

__all__ = ["REGIONS", "OperatingMapResult", "operating_map"]

#: region labels of the map, by code ("undetermined": the steady-state polynomial gave no
#: root there, which happens only far outside the slow flow's validity, e.g. Q of order 1)
REGIONS = ("single-valued", "bistable", "escape", "pull-in", "undetermined")


@dataclass(frozen=True, eq=False, repr=False)
class OperatingMapResult(Result):
    """Regions of the (σ, V_AC) plane, the fold loci, cusps and basin integrity.

    Attributes
    ----------
    sigma_hz, vac_v : grid axes [Hz], [V].
    labels : (len(vac_v), len(sigma_hz)) region codes (index into :data:`REGIONS`).
    n_stable : stable steady states at each point (below and beyond contact).
    safe_amplitude : largest drive amplitude (max of w_c) of the stable responses below
        contact [gap] (NaN: none).
    contact_limit : the drive's physical contact limit (centre deflection) [gap].
    loci : fold loci by method ("perturbation", optionally "shooting").
    basin_sigma_hz, basin_vac_v, basin_integrity : the coarse integrity grid (rows V_AC;
        NaN where not computed; 0 in the pull-in region), or empty arrays when skipped.
    success, message : False only when interrupted (the basin integrity is then partial);
        the message gives the fraction of the grid in each region and notes (failed loci).
    seconds : wall time [s].
    """

    sigma_hz: np.ndarray
    vac_v: np.ndarray
    labels: np.ndarray
    n_stable: np.ndarray
    safe_amplitude: np.ndarray
    contact_limit: float
    loci: dict[str, FoldLocusResult]
    basin_sigma_hz: np.ndarray
    basin_vac_v: np.ndarray
    basin_integrity: np.ndarray
    success: bool
    message: str
    seconds: float = 0.0

    @property
    def cusps(self) -> list[dict[str, Any]]:
        """Every cusp: ``{"method", "sigma_hz", "vac_v", "drive_max"}``."""
        return [{"method": m, "sigma_hz": c.p1, "vac_v": c.p2, "drive_max": c.drive_max}
                for m, r in self.loci.items() for c in r.cusps]

    def region_fractions(self) -> dict[str, float]:
        """Fraction of the grid in each region."""
        n = self.labels.size
        return {name: float(np.count_nonzero(self.labels == k) / n) if n else math.nan
                for k, name in enumerate(REGIONS)}

    def region_names(self) -> list[list[str]]:
        """The labels as names (rows: V_AC)."""
        return [[REGIONS[k] for k in row] for row in self.labels]

    def to_dict(self) -> dict:
        """``{"sigma_hz", "vac_v", "labels" (names, rows V_AC), "regions", "fold_locus",
        "cusps", "basin_integrity", ...}``."""
        return jsonable({
            "sigma_hz": self.sigma_hz, "vac_v": self.vac_v, "labels": self.region_names(),
            "regions": list(REGIONS), "region_fractions": self.region_fractions(),
            "n_stable": self.n_stable, "safe_amplitude": self.safe_amplitude,
            "contact_limit": self.contact_limit,
            "fold_locus": {m: {"branches": [b.to_dict() for b in r.branches],
                               "cusps": [c.to_dict() for c in r.cusps]}
                           for m, r in self.loci.items()},
            "cusps": self.cusps,
            "basin_integrity": {"sigma_hz": self.basin_sigma_hz, "vac_v": self.basin_vac_v,
                                "integrity": self.basin_integrity},
            "success": self.success, "message": self.message, "seconds": self.seconds,
        })

    def to_xarray(self):  # -> xarray.Dataset
        """Labels and amplitudes on (vac_v, sigma_hz); fold loci along ``point``."""
        from beamgyro._core.serialize import dataset, var

        g = ("vac_v", "sigma_hz")
        data: dict[str, Any] = {
            "label": var(g, self.labels, "1", "region code: " + ", ".join(
                f"{k} {n}" for k, n in enumerate(REGIONS))),
            "n_stable": var(g, self.n_stable, "1", "stable steady states"),
            "safe_amplitude": var(g, self.safe_amplitude, "1",
                                  "largest safe stable max of w_c (gap fraction)"),
            "contact_limit": var((), self.contact_limit, "1", "drive contact limit (gap)"),
            "basin_integrity": var(("basin_vac_v", "basin_sigma_hz"), self.basin_integrity,
                                   "1", "integrity measure of the safe attractor"),
        }
        for m, r in self.loci.items():
            pts = [(b.p1, b.p2) for b in r.branches]
            s = np.concatenate([p[0] for p in pts]) if pts else np.zeros(0)
            v = np.concatenate([p[1] for p in pts]) if pts else np.zeros(0)
            data[f"{m}_locus_sigma_hz"] = var(f"{m}_point", s, "Hz", f"{m} fold locus σ")
            data[f"{m}_locus_vac_v"] = var(f"{m}_point", v, "V", f"{m} fold locus V_AC")
        coords = {
            "sigma_hz": var("sigma_hz", self.sigma_hz, "Hz", "detuning sigma"),
            "vac_v": var("vac_v", self.vac_v, "V", "AC drive amplitude V_AC"),
            "basin_sigma_hz": var("basin_sigma_hz", self.basin_sigma_hz, "Hz", "detuning"),
            "basin_vac_v": var("basin_vac_v", self.basin_vac_v, "V", "V_AC"),
        }
        return dataset(data, coords, attrs={"kind": "operating map", "regions":
                                            ", ".join(REGIONS), "success": self.success,
                                            "message": self.message,
                                            "seconds": self.seconds})


def _labels(sf: Any, sigma: np.ndarray, vac: np.ndarray, contact: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    states, where, stable = [], [], []
    shape = (vac.size, sigma.size)
    found = np.zeros(shape, bool)
    unforced = not abs(sf.normal_form(1.0)["force"][0]) > 0  # V_DC = 0: no primary forcing
    for j, v in enumerate(vac):
        for i, s in enumerate(sigma):
            cands = sf.steady_candidates(float(s), float(v))
            if not cands and unforced:
                cands = [np.zeros(4)]  # the static equilibrium is the steady state
            found[j, i] = bool(cands)
            for u in cands:
                ev = np.linalg.eigvals(sf.jacobian(u, float(s), float(v)))
                states.append(u)
                where.append((j, i))
                stable.append(bool(np.all(ev.real < 0)))
    n_st = np.zeros(shape, int)
    n_safe = np.zeros(shape, int)
    safe_amp = np.full(shape, np.nan)
    if states:
        amp = sf.amplitudes(np.array(states))["drive_amplitude"]
        for (j, i), st, a in zip(where, stable, amp, strict=True):
            if not st:
                continue
            n_st[j, i] += 1
            if a < contact:
                n_safe[j, i] += 1
                safe_amp[j, i] = a if math.isnan(safe_amp[j, i]) else max(a, safe_amp[j, i])
    labels = np.where(n_safe == 0, 3, np.where(n_safe >= 2, 1, np.where(n_st > n_safe, 2, 0)))
    labels = np.where(found, labels, 4)
    return labels, n_st, safe_amp


def _integrity(rom: Any, sigma: np.ndarray, vac: np.ndarray, labels_at: Callable,
               grid: int, cycles: int) -> tuple[np.ndarray, bool]:
    """Integrity of the safe attractor per coarse point, and whether it was interrupted."""
    from beamgyro.dynamics import basin

    out = np.full((vac.size, sigma.size), np.nan)
    try:
        for j, v in enumerate(vac):
            for i, s in enumerate(sigma):
                if labels_at(float(s), float(v)) == 3:
                    out[j, i] = 0.0
                    continue
                if v == 0.0:
                    continue
                b = basin(rom, float(v), float(s), grid=grid, cycles=cycles)
                if not b.success:  # interrupted (SIGINT answered inside the basin)
                    return out, True
                if not b.attractors:
                    out[j, i] = 0.0
                    continue
                k = int(np.argmin([float(a.drive_max) for a in b.attractors]))
                out[j, i] = float(b.integrity[k]) if k < len(b.integrity) else math.nan
    except KeyboardInterrupt:
        return out, True
    return out, False


def _default_window(sf: Any, rom: Any, v_hi: float, loci: dict[str, FoldLocusResult]
                    ) -> tuple[float, float]:
    """The perturbation window at the top V_AC, narrowed to the fold loci ± a few bandwidths."""
    from beamgyro.perturbation import default_sigma_range

    lo, hi = default_sigma_range(sf, v_hi)
    lo = max(lo, -0.9 * sf.frequency_hz)
    bw = sf.frequency_hz / rom.device.operation.quality_factor_drive
    s = np.concatenate([b.p1 for r in loci.values() for b in r.branches] or [np.zeros(0)])
    if s.size:
        lo = max(lo, float(np.min(s)) - 6 * bw)
        hi = min(hi, float(np.max(s)) + 4 * bw)
    return lo, hi


def operating_map(
    rom: Any,
    *,
    sigma_range: tuple[float, float] | None = None,
    vac_range: tuple[float, float] | None = None,
    grid: int | tuple[int, int] = 41,
    basin_grid: int = 0,
    basin_cells: int = 10,
    basin_cycles: int = 30,
    shooting: bool = False,
    loci: dict[str, FoldLocusResult] | None = None,
) -> OperatingMapResult:
    """Regions of the (σ, V_AC) plane (single-valued, bistable, escape, pull-in).

    A KeyboardInterrupt (or SIGINT) during the basins returns the map with the integrity
    computed so far (``success`` False, message starting with "interrupted").

    Parameters
    ----------
    rom : ReducedOrderModel
        The ROM at its operating point, one mode per axis.
    sigma_range : tuple of float, optional
        The σ window [Hz] (default: the perturbation window at the top V_AC, narrowed to the
        fold loci ± a few bandwidths).
    vac_range : tuple of float, optional
        V_AC window [V] (default: 0 to 4 × the onset of multi-valuedness).
    grid : int or tuple of int, optional
        Points per axis (N, or (n_sigma, n_vac)).
    basin_grid : int, optional
        Points per axis of the coarse basin-integrity grid (0: skipped).
    basin_cells, basin_cycles : int, optional
        Grid and periods of each basin (keep them small).
    shooting : bool, optional
        Also compute the shooting fold locus.
    loci : dict of str to FoldLocusResult, optional
        Precomputed fold loci by method (reused instead of computed).

    Returns
    -------
    OperatingMapResult
        Region labels on the grid, stable-state counts, safe amplitudes, the fold loci and
        cusps, and the basin integrity (when ``basin_grid``).
    """
    from beamgyro.perturbation import multivaluedness_onset
    from beamgyro.perturbation.modulation import SlowFlow
    from beamgyro.statics import contact_limit

    t0 = time.perf_counter()
    nx, ny = (grid, grid) if isinstance(grid, int) else grid
    if int(nx) < 2 or int(ny) < 2:
        raise DeviceError(f"grid = {grid!r}: needs at least 2 points per axis")
    if vac_range is None:
        on = multivaluedness_onset(rom, scan_points=161)
        vtop = 4.0 * on.vac_v if on.success and math.isfinite(on.vac_v) else 2.0
        vac_range = (0.0, vtop)
    v_lo, v_hi = (check_number("vac_range[0]", vac_range[0]),
                  check_number("vac_range[1]", vac_range[1]))
    if not 0.0 <= v_lo < v_hi:
        raise DeviceError(f"vac_range = {vac_range!r}: must be increasing and >= 0")
    sf = SlowFlow(rom, v_hi)
    loci = dict(loci or {})
    notes = []
    for m in ("perturbation", "shooting") if shooting else ("perturbation",):
        if m not in loci:
            loci[m] = fold_locus(rom, m, vac_max=v_hi)
        if not loci[m].success:
            notes.append(f"{m} fold locus: {loci[m].message}")
    if sigma_range is None:
        sigma_range = _default_window(sf, rom, v_hi, loci)
    s_lo, s_hi = (check_number("sigma_range[0]", sigma_range[0]),
                  check_number("sigma_range[1]", sigma_range[1]))
    if not s_lo < s_hi:
        raise DeviceError(f"sigma_range = {sigma_range!r}: must be increasing")
    sigma = np.linspace(s_lo, s_hi, int(nx))
    vac = np.linspace(v_lo, v_hi, int(ny))
    contact = float(contact_limit(rom.device, "drive").center_deflection)
    labels, n_st, safe_amp = _labels(sf, sigma, vac, contact)
    bs = bv = np.zeros(0)
    integ = np.zeros((0, 0))
    if basin_grid:
        k = int(basin_grid)
        bs = np.linspace(s_lo, s_hi, k + 2)[1:-1]
        bv = np.linspace(v_lo, v_hi, k + 1)[1:]

        def label_at(s: float, v: float) -> int:
            return int(_labels(sf, np.array([s]), np.array([v]), contact)[0][0, 0])

        integ, stopped = _integrity(rom, bs, bv, label_at, int(basin_cells), int(basin_cycles))
        if stopped:
            notes.insert(0, "interrupted: the basin integrity is partial")
    frac = {n: float(np.mean(labels == k)) for k, n in enumerate(REGIONS)}
    msg = "; ".join(f"{n} {100 * f:.0f} %" for n, f in frac.items())
    if notes:
        msg += "; " + "; ".join(notes)
    ok = not (notes and notes[0].startswith("interrupted"))
    if not ok:
        msg = notes[0] + "; " + msg
    return OperatingMapResult(sigma, vac, labels, n_st, safe_amp, contact, loci, bs, bv, integ,
                              ok, msg, time.perf_counter() - t0)
