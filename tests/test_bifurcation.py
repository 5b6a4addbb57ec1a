"""Tests of :mod:`beamgyro.bifurcation` and :mod:`beamgyro.continuation.fold_curves`.

References: the closed-form fold conditions and cusp of the averaged Duffing oscillator;
``multivaluedness_onset`` (the normal-form polynomial's discriminant, an independent route to
the perturbation cusp); the folds located on one-parameter responses by
``perturbation.frequency_response`` / ``shooting.frequency_response`` (the engine's fold
location on a different branch); the perturbation force-response fold voltages.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest

from beamgyro.continuation import continue_branch
from beamgyro.continuation.fold_curves import continue_fold_curve
from beamgyro.device import Device, DeviceError
from beamgyro.device.operating_point import OperatingPoint
from beamgyro.rom.build import rom_at

ZETA, K = 0.05, 0.3  # damping ratio and backbone coefficient (3α/8) of the Duffing slow flow


def duffing(u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Averaged Duffing x'' + 2ζx' + x + αx³ = F cos((1+σ)t): Cartesian slow flow, p = (σ, F)."""
    s, f = p
    x, y = u
    r = x * x + y * y
    d = s - K * r
    res = np.array([-ZETA * x - d * y, -ZETA * y + d * x + f / 2])
    jac = np.array([[-ZETA + 2 * K * x * y, -d + 2 * K * y * y],
                    [d - 2 * K * x * x, -ZETA - 2 * K * x * y]])
    return res, jac


@lru_cache(maxsize=1)
def thesis_rom():
    return rom_at(Device.thesis())


@lru_cache(maxsize=4)
def locus(method: str, **kw):
    from beamgyro.bifurcation import fold_locus

    return fold_locus(thesis_rom(), method, **kw)


def _sigma_on_locus(res, vac: float) -> list[float]:
    """σ where the locus curves cross V_AC = vac (linear interpolation)."""
    out = []
    for b in res.branches:
        for i in range(b.p2.size - 1):
            a, c = b.p2[i] - vac, b.p2[i + 1] - vac
            if a == 0 or a * c < 0:
                t = a / (a - c)
                out.append(float(b.p1[i] + t * (b.p1[i + 1] - b.p1[i])))
    return out


# -----------------------------------------------------------------------------------------
def test_duffing_fold_locus_and_cusp_match_closed_form():
    f0 = 0.15
    res = continue_branch(lambda u, s: duffing(u, (s, f0))[0], np.zeros(2), -1.0,
                          jacobian=lambda u, s: (duffing(u, (s, f0))[1],
                                                 np.array([-u[1], u[0]])),
                          stability=lambda u, s, j: np.linalg.eigvals(j), p_min=-1, p_max=2,
                          ds=0.05, ds_max=0.2, max_steps=2000)
    assert len(res.folds) == 2
    fold = res.folds[0]
    fc = continue_fold_curve(duffing, fold.u, (fold.parameter, f0), scales=(1.0, 0.5),
                             p1_bounds=(-1, 2), p2_bounds=(0, 2 * f0))
    rho = (fc.u ** 2).sum(axis=1)
    s, f = fc.parameters[:, 0], fc.parameters[:, 1]
    # on a fold: G(ρ) = ρ[ζ² + (σ − Kρ)²] − F²/4 = 0 and dG/dρ = 3K²ρ² − 4Kσρ + σ² + ζ² = 0
    assert np.max(np.abs(rho * (ZETA**2 + (s - K * rho) ** 2) - f * f / 4)) < 1e-12
    assert np.max(np.abs(3 * K * K * rho**2 - 4 * K * s * rho + s * s + ZETA**2)) < 1e-10
    assert fc.n_points > 20 and f.min() < 0.06
    assert len(fc.cusps) == 1
    c = fc.cusps[0]
    # cusp: double root of dG/dρ -> σ_c = √3 ζ, F_c² = 32 ζ³ / (3√3 K)
    assert c.parameters[0] == pytest.approx(math.sqrt(3) * ZETA, rel=1e-8)
    assert c.parameters[1] == pytest.approx(math.sqrt(32 * ZETA**3 / (3 * math.sqrt(3) * K)),
                                            rel=1e-8)
    # the cusp test changes sign there, and both folds meet: p1 and p2 extremal at the cusp
    assert np.any(fc.cusp_test > 0) and np.any(fc.cusp_test < 0)
    assert c.parameters[1] * (1 - 1e-9) <= f.min() < 1.05 * c.parameters[1]


def test_perturbation_cusp_equals_onset_of_multivaluedness():
    from beamgyro.perturbation import multivaluedness_onset

    res = locus("perturbation")
    assert res.success, res.message
    assert len(res.cusps) == 1
    on = multivaluedness_onset(thesis_rom())
    c = res.cusps[0]
    assert c.p2 == pytest.approx(on.vac_v, rel=1e-6)
    assert c.p1 == pytest.approx(on.sigma_hz, abs=1e-3)
    assert c.drive_max == pytest.approx(on.drive_amplitude, rel=1e-5)


def test_perturbation_folds_of_a_branch_lie_on_the_locus():
    from beamgyro.perturbation import frequency_response

    res = locus("perturbation")
    fr = frequency_response(thesis_rom(), vac=1.2)
    assert len(fr.folds) == 2
    on = _sigma_on_locus(res, 1.2)
    for f in fr.folds:
        assert min(abs(f.parameter - s) for s in on) < 0.05  # Hz (chords of the locus)


def test_shooting_folds_of_a_branch_lie_on_the_locus():
    from beamgyro.shooting import frequency_response

    # seeded at 0.8 V, continued up to 1.3 V: the fold at 1.2 V is not the seed
    res = locus("shooting", seed=0.8, p2_range=(0.6, 1.3), vac_max=1.3)
    assert res.success, res.message
    fr = frequency_response(thesis_rom(), vac=1.2, sigma_hz=(-300.0, 200.0))
    assert fr.folds
    on = _sigma_on_locus(res, 1.2)
    for f in fr.folds:
        assert min(abs(f.parameter - s) for s in on) < 0.1


def test_shooting_cusp_separates_single_and_multi_valued_responses():
    from beamgyro.shooting import frequency_response

    res = locus("shooting", seed=0.5, p2_range=(0.25, 0.6), vac_max=0.6)
    assert len(res.cusps) == 1, res.message
    c = res.cusps[0]
    window = (c.p1 - 100.0, c.p1 + 60.0)
    above = frequency_response(thesis_rom(), vac=1.04 * c.p2, sigma_hz=window)
    below = frequency_response(thesis_rom(), vac=0.96 * c.p2, sigma_hz=window)
    assert len(above.folds) == 2 and not below.folds


def test_sigma_q_locus_cusp_is_the_onset_at_that_q():
    from beamgyro.perturbation import multivaluedness_onset

    res = locus("perturbation", parameters="sigma,q", vac=0.8, p2_range=(150.0, 450.0))
    assert len(res.cusps) == 1, res.message
    c = res.cusps[0]
    rom_q = rom_at(Device.thesis(), OperatingPoint(quality_factor=c.p2))
    assert multivaluedness_onset(rom_q).vac_v == pytest.approx(0.8, rel=1e-5)


def test_vac_vdc_locus_matches_force_response_folds():
    from beamgyro.perturbation import force_response

    res = locus("perturbation", parameters="vac,vdc", sigma_hz=-90.0, p2_range=(10.2, 11.2))
    assert res.branches, res.message
    b = res.branches[0]
    k = b.p1.size // 3
    vdc, vac = float(b.p2[k]), float(b.p1[k])
    fr = force_response(rom_at(Device.thesis(), OperatingPoint(drive_dc=vdc)), -90.0,
                        vac_max=3.0)
    assert min(abs(f.parameter - vac) for f in fr.folds) < 1e-3


def test_parse_parameters_rejects_unknown_pairs():
    from beamgyro.bifurcation import parse_parameters

    assert parse_parameters("vac,vdc") == ("vac", "drive_dc")
    with pytest.raises(DeviceError, match="parameters"):
        parse_parameters("sigma,rate")
    with pytest.raises(DeviceError):
        parse_parameters("foo,vac")


def test_fold_locus_cli_json_shape():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    out = CliRunner().invoke(app, ["fold-locus", "--method", "perturbation", "--vac-max", "1",
                                   "--json"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.stdout)
    assert {"branches", "cusps"} <= set(d)
    assert set(d["branches"][0]) >= {"sigma_hz", "vac_v", "drive_max"}
    assert set(d["cusps"][0]) >= {"sigma_hz", "vac_v"}
    bad = CliRunner().invoke(app, ["fold-locus", "--parameters", "x,y", "--json"])
    assert bad.exit_code == 2 and bad.stdout == ""


# -----------------------------------------------------------------------------------------
# continuation in an operating-point field
# -----------------------------------------------------------------------------------------
def _at(branch, value: float) -> float:
    p, a = branch.parameter, branch.drive_amplitude
    order = np.argsort(p)
    return float(np.interp(value, p[order], a[order]))


def test_parameter_response_in_drive_dc_matches_single_orbits():
    from beamgyro.bifurcation import parameter_response
    from beamgyro.shooting import periodic_orbit

    res = parameter_response(thesis_rom(), "drive_dc", 9.0, 11.5, sigma_hz=-60.0, vac=0.3)
    assert res.success, res.message
    assert res.kind == "parameter-response" and res.branches[0].parameter_name == "drive_dc_v"
    for v in (9.5, 10.5):
        orbit = periodic_orbit(rom_at(Device.thesis(), OperatingPoint(drive_dc=v)), -60.0, 0.3)
        assert _at(res.branches[0], v) == pytest.approx(orbit.drive_max, rel=2e-3)
    ds = res.to_xarray()
    assert ds["drive_dc_v"].attrs["units"] == "V"


def test_parameter_response_in_q_matches_slow_flow_steady_states():
    from beamgyro.bifurcation import parameter_response
    from beamgyro.perturbation import SlowFlow

    res = parameter_response(thesis_rom(), "q", 200.0, 1000.0, sigma_hz=-60.0, vac=0.3,
                             method="perturbation")
    assert res.success, res.message
    for q in (300.0, 800.0):
        sf = SlowFlow(rom_at(Device.thesis(), OperatingPoint(quality_factor=q)), 0.3)
        st = sf.steady_states(-60.0, 0.3)  # the branch from Q = 200 is the lowest state
        ref = float(sf.amplitudes(st[0].u[None, :])["drive_amplitude"][0])
        assert _at(res.branches[0], q) == pytest.approx(ref, rel=2e-3)


def test_parameter_response_rejects_a_range_beyond_pull_in():
    from beamgyro.bifurcation import parameter_response

    with pytest.raises(DeviceError, match="--to"):
        parameter_response(thesis_rom(), "drive_dc", 10.0, 60.0)
    with pytest.raises(DeviceError, match="parameter"):
        parameter_response(thesis_rom(), "sigma", 0.0, 1.0)


# -----------------------------------------------------------------------------------------
# the operating map and the commands
# -----------------------------------------------------------------------------------------
def test_operating_map_regions_agree_with_the_fold_locus(tmp_path):
    from beamgyro import plots
    from beamgyro.bifurcation import REGIONS, operating_map

    res = operating_map(thesis_rom(), grid=(13, 9), loci={"perturbation": locus("perturbation")})
    assert res.labels.shape == (9, 13)
    bist = REGIONS.index("bistable")
    single = REGIONS.index("single-valued")
    # below the cusp voltage the response is single-valued everywhere
    cusp = res.loci["perturbation"].cusps[0]
    assert np.all(res.labels[res.vac_v < cusp.p2] == single)
    # a bistable point lies between the two folds of the locus at its V_AC
    j, i = np.argwhere(res.labels == bist)[0]
    folds = sorted(_sigma_on_locus(res.loci["perturbation"], float(res.vac_v[j])))
    assert folds[0] < res.sigma_hz[i] < folds[-1]
    d = res.to_dict()
    assert set(d["labels"][0]) <= set(REGIONS) and d["cusps"][0]["method"] == "perturbation"
    plots.operating_map(res).savefig(tmp_path / "map.png")
    assert res.to_xarray()["label"].shape == (9, 13)


def test_commands_reject_bad_input_with_one_line():
    from typer.testing import CliRunner

    from beamgyro.cli import app

    r = CliRunner()
    for args in (["operating-map", "--grid", "1", "--json"],
                 ["operating-map", "--vac-range", "1,0", "--json"],
                 ["parameter-response", "--parameter", "drive_dc", "--from", "10", "--to", "60",
                  "--json"],
                 ["parameter-response", "--parameter", "sigma", "--from", "0", "--to", "1"]):
        out = r.invoke(app, args)
        assert out.exit_code == 2, (args, out.output)
        assert out.stdout == "" and out.stderr.count("\n") == 1


def test_locus_seeded_by_a_computed_response_has_the_same_cusp():
    from beamgyro.perturbation import frequency_response

    fr = frequency_response(thesis_rom(), vac=1.2)
    seeded = locus("perturbation", seed=1.2, seed_response=fr)
    assert len(seeded.cusps) == 1
    ref = locus("perturbation").cusps[0]
    assert seeded.cusps[0].p2 == pytest.approx(ref.p2, rel=1e-8)
    assert seeded.cusps[0].p1 == pytest.approx(ref.p1, abs=1e-6)
