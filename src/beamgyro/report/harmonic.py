"""Report section of the harmonic-balance capability: convergence in H against shooting, the
HB branch against the shooting branch, and the drive backbone over the shooting responses.

One reproduction row: the thesis' cyclic fold at V_AC = 1.2 V (§5.6.2, found there by
shooting) located by harmonic balance; the thesis has no harmonic-balance or backbone numbers
(its effective nonlinearity, eq. 4.52, is checked against the backbone slope in the tests).
"""

from __future__ import annotations

import math

import numpy as np

from beamgyro import plots
from beamgyro._core.memo import memo
from beamgyro.device import Device
from beamgyro.harmonic import DEFAULT_HARMONICS, harmonic_orbit
from beamgyro.harmonic import frequency_response as hb_frequency_response
from beamgyro.harmonic.backbone import backbone
from beamgyro.harmonic.core import Basis
from beamgyro.harmonic.rom import Extremes, RomSystem, harmonic_options
from beamgyro.report.base import ReproductionRow, Section, Table
from beamgyro.report.values import ReportValues, report_values
from beamgyro.rom.build import rom_at
from beamgyro.shooting import frequency_response as shooting_frequency_response
from beamgyro.shooting import periodic_orbits

__all__ = ["ORDER", "ROWS", "SECTIONS", "harmonic_rows", "harmonic_section"]

ORDER = 55

_RANGE = (-300.0, 200.0)  # the thesis device's window (reproduction row)


def _coefficients(rom, orbit, h: int) -> np.ndarray:
    """Fourier coefficients (2H+1, n) of a shooting orbit's modal coordinates (one mode)."""
    q = np.column_stack([orbit.samples[:-1, 0] / rom.gamma[0],
                         orbit.samples[:-1, 2] / rom.chi[0]])
    spec = np.fft.rfft(q, axis=0) / q.shape[0]
    out = np.zeros((2 * h + 1, 2))
    out[0] = spec[0].real
    for k in range(1, min(h, spec.shape[0] - 1) + 1):
        out[2 * k - 1] = 2 * spec[k].real
        out[2 * k] = -2 * spec[k].imag
    return out


def _convergence(rom, vac: float, sh, sigmas: tuple[float, ...]
                 ) -> tuple[Table, dict[int, float]]:
    orbits = [o for s in sigmas for o in periodic_orbits(rom, s, vac, response=sh).orbits]
    rows, errs = [], {}
    for h in range(1, 9):
        sysm = RomSystem(rom, "sigma_hz", vac, harmonic_options(harmonics=h))
        ext = Extremes(sysm, Basis(h))
        emax = emin = emu = 0.0
        for o in orbits:
            c, mu, ok, _ = harmonic_orbit(sysm.system, _coefficients(rom, o, h), o.sigma_hz,
                                          harmonics=h)
            if not ok:
                emax = emin = emu = math.nan
                break
            dmax, dmin, _, _ = ext(c)
            emax, emin = max(emax, abs(dmax - o.drive_max)), max(emin, abs(dmin - o.drive_min))
            emu = max(emu, float(np.max(np.abs(np.sort_complex(mu)
                                               - np.sort_complex(o.multipliers)))))
        errs[h] = emax
        rows.append([str(h), f"{emax:.2e}", f"{emin:.2e}", f"{emu:.2e}"])
    return Table(["H", "max |Δ max w_c| [gap]", "max |Δ min w_c| [gap]",
                  "max |Δμ| (Hill vs monodromy)"], rows), errs


def harmonic_section(device: Device, values: ReportValues | None = None) -> Section:
    """HB vs shooting (convergence in H, branch, timing) and the drive backbone overlay.

    Parameters
    ----------
    device : Device
        The device of the report.
    values : ReportValues, optional
        The report's operating values (V_AC, σ window and orbit σ; default: derived).

    Returns
    -------
    Section
        The report section: the HB-vs-shooting tables (convergence in H, branch) and the
        convergence and backbone figures.
    """
    values = values or report_values(device)
    rom = rom_at(device)
    vac = values.vacs[-1]
    window = values.sigma_range
    sigmas = values.harmonic_sigmas
    shooting = {f"V_AC = {v:g} V": memo(shooting_frequency_response, rom, v, window,
                                        ac_squared=True) for v in values.vacs}
    sh = shooting[f"V_AC = {vac:g} V"]
    hb = memo(hb_frequency_response, rom, vac, window)
    conv, errs = _convergence(rom, vac, sh, sigmas)
    fold_rows = []
    for name, res in (("shooting", sh), (f"harmonic balance, H = {DEFAULT_HARMONICS}", hb)):
        folds = "; ".join(f"{f.parameter:.3f} Hz @ {f.drive_amplitude:.4f}" for f in res.folds)
        peak = max((float(np.nanmax(b.drive_amplitude)) for b in res.branches),
                   default=math.nan)
        fold_rows.append([name, folds or "—", f"{peak:.5f}", str(res.n_points),
                          f"{res.seconds:.2f}"])
    bb = memo(backbone, rom, "drive", points=40, harmonics=12, energy_fraction=0.95)
    blocks: list = [
        "Harmonic balance (`--method harmonic-balance`): the forced periodic orbit of the full "
        "ROM as H harmonics of the forcing frequency per coordinate; the exact electrostatic "
        "force is evaluated at N ≥ 4H+4 phase samples and projected back (alternating "
        "frequency/time method), its Jacobian likewise; continuation in σ with the one "
        "continuation engine; stability from Hill's method (eigenvalues of the Hill matrix, the "
        "physical 2n picked by the eigenvector criterion). docs/harmonic_balance.md.",
        f"**Convergence in H** — V_AC = {vac:g} V, orbits of every shooting branch crossing "
        f"σ = {', '.join(f'{s:g}' for s in sigmas)} Hz (stable and unstable): HB orbit by "
        "Newton at the same σ from the shooting orbit's Fourier coefficients, compared with the "
        "shooting orbit (max and min of w_c over the period, Floquet multipliers).",
        conv,
        f"**Branch** — the whole frequency-response at V_AC = {vac:g} V by both methods (same "
        "continuation settings; times of this run, not a benchmark: benchmarks/"
        "bench_harmonic.py).",
        Table(["method", "cyclic folds (σ, max w_c)", "max w_c", "points", "time [s]"],
              fold_rows),
        ("harmonic_convergence", plots.harmonic_convergence({f"V_AC = {vac:g} V": errs})),
        "**Backbone** — the drive axis' undamped, unforced nonlinear normal mode (conservative "
        "orbits by harmonic balance, H = 12, continued from the linear mode at the DC "
        f"equilibrium, f → {bb.linear_frequency_hz:.2f} Hz as A → 0, to "
        f"{100 * float(np.nanmax(bb.energy_fraction)) if bb.energy_fraction.size else 0:.0f} % "
        "of the homoclinic energy), dotted, over the shooting frequency-responses "
        "((max − min)/2 of w_c): the peaks of the forced responses lie on it. "
        + bb.message + ".",
        ("backbone_overlay", plots.backbone_overlay(bb, shooting, None)),
    ]
    return Section("Harmonic balance and backbone curves", blocks)


def harmonic_rows() -> list[ReproductionRow]:
    """§5.6.2 cyclic fold σ at V_AC = 1.2 V by harmonic balance (the thesis: shooting).

    Returns
    -------
    list of ReproductionRow
        One row: the §5.6.2 cyclic fold by harmonic balance on the thesis device.
    """
    rom = rom_at(Device.thesis())
    hb = memo(hb_frequency_response, rom, 1.2, _RANGE)
    sigma = hb.folds[0].parameter if hb.folds else math.nan
    return [ReproductionRow(
        "§5.6.2", f"cyclic fold σ, V_AC = 1.2 V (harmonic balance, H = {DEFAULT_HARMONICS})",
        -132.81, round(sigma, 3), "Hz",
        "the same fold as the shooting row above (agreement with shooting < 1e-6 Hz): the "
        "difference to the thesis is that row's (the V_AC² term of the exact force, and the "
        "thesis' value being a last computed point before the fold).")]


SECTIONS = [harmonic_section]
ROWS = [harmonic_rows]
