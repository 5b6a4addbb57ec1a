"""The one contact criterion (the body's far edge) and the validity flags (issue 22, items 4-5).

References: the Euler-Bernoulli cantilever under a tip force and moment (closed form), finite
differences of the exact static shape and of the mode shapes with the body length of the
device file, the N-mode Galerkin statics converging to the exact structure, energy
conservation of the undamped unforced motion, and the closed-form error of the cubic force
expansion.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import DEVICE_DIR as DEVICES
from conftest import other_device

from beamgyro.device import Device
from beamgyro.equilibrium import static_structure
from beamgyro.model import nondimensionalize
from beamgyro.rom.model import ReducedOrderModel
from beamgyro.statics import contact_limit, pull_in

H = 1e-5  # finite-difference step in x̂


def _slope(f, x: float = 1.0) -> float:
    """One-sided second-order finite difference of f at x (from the left)."""
    return (3 * f(x) - 4 * f(x - H) + f(x - 2 * H)) / (2 * H)


def _body(device: Device) -> tuple[float, float]:
    """(half body length, body length) over the beam length, from the device file."""
    lm = device.body.length / device.beam.length
    return 0.5 * lm, lm


# -------------------------------------------------------------------------------------------
# the criterion against independent computations of the body edge
# -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["designer", "thesis"])
def test_contact_limit_is_the_euler_bernoulli_tip_closed_form(name):
    """Ω = 0, no rotary inertia in statics: w(1) = F/3 + M/2, w'(1) = F/2 + M with M = ê F."""
    dev = Device.thesis() if name == "thesis" else other_device(name)
    e, _ = _body(dev)
    w1, s1 = 1 / 3 + e / 2, 1 / 2 + e
    expected = (w1 + e * s1) / (w1 + 2 * e * s1)
    assert contact_limit(dev, "drive").center_deflection == pytest.approx(expected, rel=1e-12)
    if name == "designer":  # the hand check: the body edge touches at 0.775 gap
        assert expected == pytest.approx(0.775, abs=1e-12)


def test_contact_limit_from_the_exact_static_shape(any_device):
    """The edge w(1) + L_M w'(1)/L of the exact static shape (finite differences), both axes."""
    g = nondimensionalize(any_device)
    e, lm = _body(any_device)
    for axis in ("drive", "sense"):
        for rate in (0.0, 5e4):
            st = static_structure(g, g.axis(axis), g.rate_hat_from_deg_s(rate))

            def w(x, st=st):
                return float(st.shape(x)[0])

            centre, edge = w(1.0) + e * _slope(w), w(1.0) + lm * _slope(w)
            got = contact_limit(any_device, axis, rate).center_deflection
            assert got == pytest.approx(centre / edge, rel=1e-7)
            assert got < 1.0


def test_edge_coefficients_from_the_mode_shapes(any_device):
    """e_i = ψ_i(1) + L_M ψ_i'(1)/L by finite differences; one mode: centre limit γ₁/e₁."""
    rom = ReducedOrderModel.from_device(any_device, 3, check=False)
    e, lm = _body(any_device)
    for shapes, factors, centre in ((rom.drive_shapes, rom.edge_factors[0], rom.gamma),
                                    (rom.sense_shapes, rom.edge_factors[1], rom.chi)):
        for k, psi in enumerate(shapes):
            def f(x, psi=psi):
                return float(psi(x))

            assert factors[k] == pytest.approx(f(1.0) + lm * _slope(f), rel=1e-6, abs=1e-7)
            assert centre[k] == pytest.approx(f(1.0) + e * _slope(f), rel=1e-6, abs=1e-7)
    one = ReducedOrderModel.from_device(any_device, 1, check=False)
    for axis in ("drive", "sense"):
        # the first mode shape and the static shape give the same limit to 0.2 %
        assert one.centre_at_contact(axis) == pytest.approx(
            contact_limit(any_device, axis).center_deflection, rel=2e-3)


def test_multimode_edge_converges_to_the_exact_static_edge(any_device):
    """The N-mode static equilibrium's edge / centre tends to the exact structure's."""
    exact = 1.0 / static_structure(nondimensionalize(any_device),
                                   nondimensionalize(any_device).axis("drive"), 0.0).tip_ratio
    errors = []
    for n in (1, 2, 4):
        rom = ReducedOrderModel.from_device(any_device, n, check=False)
        r = rom.with_operation(check=False, drive_dc=0.3 * pull_in(any_device).voltage_v,
                               sense_dc=0.0)
        s = r.static_equilibrium()
        errors.append(abs(r.center_deflections(s)[0] / r.edge_deflections(s)[0] - exact))
    assert errors[2] < errors[0] and errors[2] < 1e-5


# -------------------------------------------------------------------------------------------
# every analysis stops at the edge
# -------------------------------------------------------------------------------------------
def test_designer_closed_loop_at_drive_amplitude_0_8_ends_in_contact():
    """The issue's case: the AGC drives w_c beyond the edge contact (0.775): contact, not ok."""
    from beamgyro.gyro.simulate import GyroOptions, simulate_gyro
    from beamgyro.operating import rom_at

    rom = rom_at(other_device("designer"))
    run = simulate_gyro(rom, GyroOptions(fidelity="envelope", drive_amplitude=0.8,
                                         duration_s=1.0))
    assert run.outcome == "contact" and not run.success
    assert run.simulated_s < 1.0  # stopped at contact
    peak = float(np.max(run.record[:, 15]))  # drive_max: largest w_c of a record block
    limit = contact_limit(rom.device).center_deflection
    assert 0.7 < peak <= limit + 1e-3  # it stopped where the edge touched, below w_c = 1


def test_designer_full_closed_loop_stops_where_the_edge_touches():
    """Carrier-resolved loop: contact at the step where w_c reaches γ₁/e₁ (not 1)."""
    from beamgyro.gyro.simulate import GyroOptions, simulate_gyro
    from beamgyro.operating import rom_at

    rom = rom_at(other_device("designer"))
    run = simulate_gyro(rom, GyroOptions(fidelity="full", drive_amplitude=0.8,
                                         duration_s=2.0))
    assert run.outcome == "contact" and run.simulated_s < 2.0
    limit = rom.centre_at_contact("drive")
    # the last record row is the block of the contact; its largest w_c is the last step's,
    # within one of the 24 steps per cycle below the edge contact
    assert limit - 5e-3 < float(run.record[-1, 15]) < limit


def test_cli_simulate_reaches_contact_at_the_edge(tmp_path):
    """``simulate`` on the designer device: an undamped orbit whose turning point lies between
    the edge contact and the saddle (energy reference) ends in contact."""
    from typer.testing import CliRunner

    import beamgyro.dynamics as dy
    from beamgyro.cli import app
    from beamgyro.numerics.roots import brentq
    from beamgyro.operating import rom_at

    path = str(DEVICES / "designer.toml")
    rom = rom_at(other_device("designer"))
    sep = dy.separatrix(rom)
    w_turn = 0.5 * (rom.centre_at_contact("drive") + sep.saddle[0])
    ws, vs = (float(v) for v in rom.center_deflections(rom.static_equilibrium_cached))
    level = float(dy.drive_plane_energy(rom, w_turn, 0.0))
    v0 = brentq(lambda v: float(dy.drive_plane_energy(rom, ws, v)) - level, 0.0, 10.0)
    res = CliRunner().invoke(app, ["simulate", "-d", path, "--vac", "0", "--undamped",
                                   f"--initial={ws!r},{v0!r},{vs!r},0", "--cycles", "3",
                                   "--no-classify", "--json"])
    out = json.loads(res.stdout)
    assert out["outcome"] == "contact" and out["contact_axis"] == "drive", res.output
    assert out["pull_in_cycle"] == 1


@pytest.mark.parametrize("name", ["designer", "lowq_rect"])
def test_simulate_stops_at_the_edge_energy_reference(name):
    """Undamped, unforced: the orbit's turning point w_T (energy conservation) lies between the
    edge contact and the saddle; with the edge criterion the run is contact (at the edge), with
    the centre criterion it stays bounded."""
    import beamgyro.dynamics as dy
    from beamgyro.numerics.roots import brentq
    from beamgyro.operating import rom_at

    rom = rom_at(other_device(name))
    sep = dy.separatrix(rom)
    edge = rom.centre_at_contact("drive")
    assert edge < sep.saddle[0]
    w_turn = 0.5 * (edge + sep.saddle[0])
    ws = float(rom.center_deflections(rom.static_equilibrium_cached)[0])
    vs = float(rom.center_deflections(rom.static_equilibrium_cached)[1])
    level = float(dy.drive_plane_energy(rom, w_turn, 0.0))
    v0 = brentq(lambda v: float(dy.drive_plane_energy(rom, ws, v)) - level, 0.0, 10.0)
    ic = (ws, v0, vs, 0.0)
    a = dy.simulate(rom, 0.0, 0.0, ic, 3, damped=False, classify=False)
    b = dy.simulate(rom, 0.0, 0.0, ic, 3, damped=False, classify=False, method="DOP853",
                    rtol=1e-11, atol=1e-13)
    c = dy.simulate(rom, 0.0, 0.0, ic, 3, damped=False, classify=False, contact="centre",
                    samples_per_cycle=256)
    assert a.outcome == b.outcome == "contact" and a.contact_axis == "drive"
    assert a.drive[-1] == pytest.approx(edge, abs=2e-6)
    assert b.drive[-1] == pytest.approx(edge, abs=2e-6)
    assert c.outcome == "bounded"
    assert w_turn - 2e-4 < np.max(c.drive) < w_turn + 1e-5  # sampled: at most the turn


def test_basin_labels_points_reaching_the_edge_as_contact():
    """Undamped unforced basin: safe iff the energy orbit's turning point is below the edge."""
    import beamgyro.dynamics as dy
    from beamgyro.numerics.roots import brentq
    from beamgyro.operating import rom_at

    rom = rom_at(other_device("designer"))
    sep = dy.separatrix(rom)
    edge = rom.centre_at_contact("drive")
    b = dy.basin(rom, 0.0, 0.0, damped=False, grid=(21, 15), cycles=4)
    centre_w = sep.center[0]
    for j, v in enumerate(b.wcdot):
        for i, w in enumerate(b.wc):
            en = float(dy.drive_plane_energy(rom, w, v))
            if not (en < sep.energy_saddle and w < sep.saddle[0]):
                continue  # outside the homoclinic orbit: contact by either criterion
            turn = brentq(lambda x, en=en: float(dy.drive_plane_energy(rom, x, 0.0)) - en,
                          centre_w, sep.saddle[0])
            if abs(turn - edge) < 2e-3:
                continue  # too close to call on the grid's integration tolerance
            assert (b.labels[j, i] == 0) == (turn < edge), (w, v, turn)


def test_perturbation_response_past_contact_is_flagged_and_shooting_stops_there():
    """Force-responses on the designer device: multiple scales runs past the edge contact at
    σ = −300 Hz (flagged, success False); shooting ends its branch at it at σ = 0 (a contact
    point; at σ = −300 Hz the full ROM folds back below it)."""
    from beamgyro import perturbation, shooting
    from beamgyro.operating import rom_at

    rom = rom_at(other_device("designer"))
    limit = rom.centre_at_contact("drive")
    fr = perturbation.force_response(rom, -300.0, vac_max=3.0)
    assert not fr.success and not fr.validity["valid"] and fr.validity["beyond_contact"]
    assert "contact" in fr.message
    flagged = 0
    for b in fr.branches:
        assert np.array_equal(b.beyond_contact, b.drive_amplitude >= limit + 1e-5)
        flagged += int(b.beyond_contact.sum())
    assert flagged > 0
    assert fr.validity["max_drive_edge"] > 1.0
    d = json.loads(json.dumps(fr.to_dict()))
    assert {"validity", "warnings"} <= set(d)
    assert any(True in br["beyond_contact"] for br in d["branches"])
    assert fr.validity["beyond_weak_nonlinearity"] and fr.warnings
    sh = shooting.force_response(rom, 0.0, vac_max=8.0, two_sided=False)
    cut = [p for p in sh.special_points if p.kind == "contact"]
    assert len(cut) == 1 and cut[0].drive_amplitude == pytest.approx(limit, abs=1e-5)
    assert all(np.max(b.drive_amplitude) < limit + 1e-5 for b in sh.branches)
    assert sh.validity["valid"] and not sh.validity["beyond_contact"]


# -------------------------------------------------------------------------------------------
# validity flags
# -------------------------------------------------------------------------------------------
def test_weak_nonlinearity_bound_is_the_cubic_expansion_error():
    from beamgyro.response import (
        WEAK_NONLINEARITY_BOUND,
        WEAK_NONLINEARITY_ERROR,
        weak_nonlinearity_error,
    )

    x = np.linspace(0.0, 0.9, 19)
    direct = 1.0 - (1 + 2 * x + 3 * x**2 + 4 * x**3) * (1 - x) ** 2
    np.testing.assert_allclose(weak_nonlinearity_error(x), direct, atol=1e-14)
    assert weak_nonlinearity_error(WEAK_NONLINEARITY_BOUND) == pytest.approx(
        WEAK_NONLINEARITY_ERROR, rel=1e-12)


@pytest.mark.parametrize("name", ["designer", "lowq_rect"])
def test_operation_near_pull_in_warns(name):
    from beamgyro import perturbation
    from beamgyro.operating import rom_at
    from beamgyro.validity import PULL_IN_WARNING_FRACTION, operating_warnings

    dev = other_device(name)
    rate = dev.operation.rotation_rate_deg_s
    vp = pull_in(dev, "drive", rate).voltage_v
    near = dev.with_operation(drive_dc=0.95 * vp)
    far = dev.with_operation(drive_dc=0.85 * vp)
    assert PULL_IN_WARNING_FRACTION == 0.9
    warned = operating_warnings(near)
    assert len(warned) == 1 and "operation.drive_dc" in warned[0] and "95 %" in warned[0]
    assert not [w for w in operating_warnings(far) if "drive_dc" in w]
    vps = pull_in(dev, "sense", rate).voltage_v
    both = dev.with_operation(drive_dc=0.95 * vp, sense_dc=0.93 * vps)
    assert len(operating_warnings(both)) == 2
    fr = perturbation.frequency_response(rom_at(near), vac=1e-3)
    assert fr.validity["near_pull_in"] and any("near pull-in" in w for w in fr.warnings)
    assert json.loads(json.dumps(fr.to_dict()))["warnings"]
    assert math.isfinite(vp)


def test_report_table_flags_multiple_scales_past_contact():
    """The issue's report table (peak drive 133 % and 230 % of the gap) says they are invalid."""
    from beamgyro.report import perturbation as rp
    from beamgyro.report.base import Table
    from beamgyro.report.values import report_values

    dev = other_device("designer")
    # the report derives its V_AC from the device now (issue 22 item 8); the table
    # came from the thesis' 0.3 / 0.7 / 1.2 V, passed here explicitly
    sec = rp.frequency_response_section(dev, report_values(dev, vac=(0.3, 0.7, 1.2)))
    table = next(b for b in sec.blocks if isinstance(b, Table))
    col = table.header.index("validity")
    peak = table.header.index("peak drive [% gap]")
    limit = 100 * contact_limit(other_device("designer")).center_deflection
    for row in table.rows:
        past = float(row[peak]) > limit + 1.0
        assert row[col].startswith("invalid") == past, row
    assert sum(r[col].startswith("invalid") for r in table.rows) >= 2
