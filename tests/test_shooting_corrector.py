"""The Broyden corrector of shooting continuation traces the same branch as Newton.

``ShootingOptions(corrector="broyden")`` (:mod:`beamgyro.shooting.corrector`) replaces the
engine's Newton corrector (the variational equations at every iterate) by Broyden updates of
the monodromy matrix with state-only periods and one variational period at the converged
point. Its branch must be Newton's: the same folds, the same points where the two step
sequences coincide, every point a fixed point of the exact period map with the multipliers of
its exact monodromy matrix, and the orbits of the SciPy reference flow
(:mod:`beamgyro.shooting.generic`, ``method="scipy"``) at a few points.
"""

from __future__ import annotations

import numpy as np
import pytest

from beamgyro.continuation import continue_branch
from beamgyro.device import Device, DeviceError
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.shooting import force_response, frequency_response, periodic_orbit
from beamgyro.shooting.flow import RomData, RomFlow, shooting_options
from beamgyro.shooting.response import sweep_branches

VAC, RANGE = 1.2, (-300.0, 200.0)  # the thesis branch (Figs. 5.1, 5.12: one cyclic fold)


@pytest.fixture(scope="module")
def rom():
    return ReducedOrderModel.from_device(Device.thesis())


@pytest.fixture(scope="module")
def both(rom):
    return {c: frequency_response(rom, VAC, RANGE, corrector=c) for c in ("newton", "broyden")}


def _mu(b, idx):
    return b.extra["multipliers_real"][idx] + 1j * b.extra["multipliers_imag"][idx]


def test_same_folds_branches_and_ends(both):
    a, b = both["newton"], both["broyden"]
    assert a.success and b.success
    assert len(a.branches) == len(b.branches) == 2
    assert len(a.folds) == len(b.folds) == 1
    for fa, fb in zip(a.folds, b.folds, strict=True):
        assert abs(fa.parameter - fb.parameter) < 1e-7  # Hz
        assert abs(fa.drive_amplitude - fb.drive_amplitude) < 1e-8
        assert abs(fa.sense_amplitude - fb.sense_amplitude) < 1e-10
    assert [p.kind for p in a.special_points] == [p.kind for p in b.special_points]
    for ba, bb in zip(a.branches, b.branches, strict=True):
        assert ba.parameter[0] == bb.parameter[0] and ba.parameter[-1] == bb.parameter[-1]
        np.testing.assert_allclose(bb.extra["state"][[0, -1]], ba.extra["state"][[0, -1]],
                                   atol=1e-9)
        # the step sequences differ at most by a few steps (same step control, other counts)
        assert abs(ba.parameter.size - bb.parameter.size) <= 0.1 * ba.parameter.size


def test_points_at_the_same_sigma_agree(both):
    a, b = both["newton"], both["broyden"]
    shared = 0
    for ba, bb in zip(a.branches, b.branches, strict=True):
        _, ia, ib = np.intersect1d(np.round(ba.parameter, 8), np.round(bb.parameter, 8),
                                   return_indices=True)
        shared += ia.size
        np.testing.assert_allclose(bb.extra["state"][ib], ba.extra["state"][ia], atol=1e-9)
        np.testing.assert_allclose(bb.drive_amplitude[ib], ba.drive_amplitude[ia], atol=1e-8)
        np.testing.assert_allclose(bb.sense_amplitude[ib], ba.sense_amplitude[ia], atol=1e-10)
        # Newton's Jacobian is that of its last iterate, within the tolerance of the point
        np.testing.assert_allclose(_mu(bb, ib), _mu(ba, ia), atol=1e-7)
        assert np.array_equal(bb.stable[ib], ba.stable[ia])
    assert shared >= 0.6 * a.n_points  # the first branch: the same steps throughout


def test_every_point_is_a_fixed_point_of_the_exact_period_map(rom, both):
    """An independent check of every Broyden point, wherever its steps differ from Newton's:
    one variational period from the stored state returns to it, and the stored multipliers
    are the eigenvalues of that period's monodromy matrix."""
    flow = RomFlow(RomData(rom), "sigma_hz", VAC, shooting_options())
    for b in both["broyden"].branches:
        for i, (x, s) in enumerate(zip(b.extra["state"], b.parameter, strict=True)):
            xt, phi, _ = flow(x, float(s))
            assert np.max(np.abs(xt - x)) < 1e-8 * (1.0 + np.max(np.abs(x)))
            mu = np.linalg.eigvals(phi)
            np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(_mu(b, [i])[0]),
                                       atol=1e-7)
        stable = np.max(np.abs(_mu(b, slice(None))), axis=1) < 1.0
        assert np.array_equal(stable, b.stable)


def test_points_match_the_scipy_reference_orbits(rom, both):
    """Stable and unstable points against solve_ivp (DOP853, rtol 1e-11) shooting."""
    b1 = both["broyden"].branches[1]  # lower stable, then unstable middle branch
    unstable = np.where(b1.stable, np.inf, 0.0)
    picks = [int(np.argmax(b1.stable & (b1.parameter > -200.0))),  # lower, σ ≈ −200 Hz
             int(np.argmax(~b1.stable)) + 3,  # middle, just past the fold
             int(np.argmin(np.abs(b1.parameter + 250.0) + unstable))]  # middle, σ ≈ −250 Hz
    assert list(b1.stable[picks]) == [True, False, False]
    b0 = both["broyden"].branches[0]  # the upper branch
    cases = [(b1, i) for i in picks] + [(b0, len(b0.parameter) // 3)]
    for b, i in cases:
        x, s = b.extra["state"][i], float(b.parameter[i])
        ref = periodic_orbit(rom, s, VAC, initial=x, method="scipy")
        assert ref.success
        np.testing.assert_allclose(x, ref.state, atol=1e-8)
        np.testing.assert_allclose(np.sort_complex(_mu(b, [i])[0]),
                                   np.sort_complex(ref.multipliers), atol=1e-7)
        assert bool(b.stable[i]) == bool(ref.stable)
        assert abs(b.drive_amplitude[i] - ref.drive_max) < 1e-6


def test_one_variational_period_per_point(rom):
    """The point of the method (counts, not times): about one variational period per point
    (Newton: about three) and fewer period integrations in all."""
    counts = {}
    for c in ("newton", "broyden"):
        opts = shooting_options(corrector=c)
        data = RomData(rom, opts.contact)
        flow = RomFlow(data, "sigma_hz", VAC, opts)
        bw = data.f_q / rom.device.operation.quality_factor_drive
        branches, _ = sweep_branches(flow, *RANGE, opts, bw, 0.02, 0.08, None, True)
        pts = sum(br.n_points for br in branches)
        counts[c] = {k: v / pts for k, v in flow.counts.items()}
    assert counts["newton"]["variational"] > 2.5 and counts["newton"]["state"] == 0
    assert counts["broyden"]["variational"] < 1.3
    assert counts["broyden"]["variational"] + counts["broyden"]["state"] < 3.0


def test_force_response_turning_points_and_contact_agree(rom):
    a, b = (force_response(rom, -245.0, vac_max=3.0, corrector=c) for c in ("newton", "broyden"))
    assert a.success and b.success and len(a.folds) == len(b.folds) >= 1
    for fa, fb in zip(a.folds, b.folds, strict=True):
        assert abs(fa.parameter - fb.parameter) < 1e-8  # V
        assert abs(fa.drive_amplitude - fb.drive_amplitude) < 1e-8
    a, b = (frequency_response(rom, VAC, RANGE, contact_threshold=0.45, two_sided=False,
                               corrector=c) for c in ("newton", "broyden"))
    assert "contact" in b.message and b.special_points[-1].kind == "contact"
    assert a.message == b.message
    assert abs(a.special_points[-1].parameter - b.special_points[-1].parameter) < 1e-7


def test_two_modes_per_axis(rom):
    from beamgyro.rom.build import rom_at

    rom2 = rom_at(Device.thesis(), n_modes=2)
    a, b = (frequency_response(rom2, VAC, (-200.0, 0.0), corrector=c)
            for c in ("newton", "broyden"))
    assert a.success and b.success and len(a.folds) == len(b.folds) == 1
    assert abs(a.folds[0].parameter - b.folds[0].parameter) < 1e-7


def test_corrector_option_is_checked():
    with pytest.raises(DeviceError, match="corrector"):
        shooting_options(corrector="chord")
    assert shooting_options(corrector="broyden").corrector == "broyden"


def test_engine_takes_a_custom_corrector():
    """The engine hook: the caller's corrector replaces Newton on the bordered system (here a
    plain Newton on the unit circle written out), its failures shorten the step."""
    calls = []

    def residual(u, p):
        return np.array([u[0] ** 2 + p**2 - 1.0])

    def jacobian(u, p):
        return np.array([[2 * u[0]]]), np.array([2 * p])

    def corrector(z_guess, z_ref, border, s, max_dev, final_jacobian=False):
        calls.append(s)
        if len(calls) == 3:
            return None, None, None, 1, "refused once"
        z = z_guess.copy()
        for k in range(1, 20):
            ju, jq = jacobian(z[:1], z[1])
            a = np.array([[ju[0, 0], jq[0]], border])
            rhs = np.array([residual(z[:1], z[1])[0], border @ (z - z_ref) - s])
            dz = np.linalg.solve(a, rhs)
            z = z - dz
            if np.max(np.abs(dz)) < 1e-12:
                ju, jq = jacobian(z[:1], z[1])
                return z, ju, jq, k, ""
        return None, None, None, 20, "no convergence"

    res = continue_branch(residual, np.array([1.0]), 0.0, jacobian=jacobian, ds=0.1,
                          ds_max=0.1, p_max=0.9, corrector=corrector)
    assert res.success and len(calls) == res.n_corrections >= res.n_steps + 1
    assert res.n_rejected == 1
    np.testing.assert_allclose(res.u[:, 0] ** 2 + res.parameter**2, 1.0, atol=1e-12)
    assert res.parameter[-1] == pytest.approx(0.9)
