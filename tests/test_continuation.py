"""Tests of the generic pseudo-arclength continuation engine."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from beamgyro.continuation import ContinuationResult, continue_branch, locate_fold

# ----------------------------------------------------------------------------------------
# Duffing oscillator x'' + 2 zeta x' + x + g x^3 = F cos(w t), x ~ A cos wt + B sin wt
# ----------------------------------------------------------------------------------------
ZETA, G, F = 0.05, 0.2, 0.3
C = 0.75 * G


def hb_residual(u: np.ndarray, w: float) -> np.ndarray:
    A, B = u
    k = 1.0 - w * w + C * (A * A + B * B)
    return np.array([k * A + 2 * ZETA * w * B - F, k * B - 2 * ZETA * w * A])


def hb_jacobian(u: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray]:
    A, B = u
    k = 1.0 - w * w + C * (A * A + B * B)
    ju = np.array(
        [
            [k + 2 * C * A * A, 2 * ZETA * w + 2 * C * A * B],
            [2 * C * A * B - 2 * ZETA * w, k + 2 * C * B * B],
        ]
    )
    jp = np.array([-2 * w * A + 2 * ZETA * B, -2 * w * B - 2 * ZETA * A])
    return ju, jp


def slow_flow(u: np.ndarray, w: float) -> np.ndarray:
    """First-order averaged (van der Pol) equations (A', B'), written independently of HB."""
    A, B = u
    a2 = A * A + B * B
    # first harmonic of h = F cos - 2 zeta x' - g x^3 - (1 - w^2) x
    h_cos = F - 2 * ZETA * w * B - 0.75 * G * a2 * A - (1 - w * w) * A
    h_sin = 2 * ZETA * w * A - 0.75 * G * a2 * B - (1 - w * w) * B
    return np.array([-h_sin / (2 * w), h_cos / (2 * w)])


def slow_flow_eigenvalues(u: np.ndarray, w: float, ju: np.ndarray) -> np.ndarray:
    """Eigenvalues of the slow-flow Jacobian by central differences of slow_flow.

    Deliberately does not use the harmonic-balance Jacobian ``ju`` handed in by the engine.
    """
    h = 1e-6
    js = np.empty((2, 2))
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        js[:, k] = (slow_flow(u + e, w) - slow_flow(u - e, w)) / (2 * h)
    return np.linalg.eigvals(js)


def amplitude_relation(a2: np.ndarray, w: np.ndarray) -> np.ndarray:
    return a2 * ((1 - w**2 + C * a2) ** 2 + (2 * ZETA * w) ** 2) - F**2


def reference_folds() -> list[tuple[float, float]]:
    """Folds (w, a) of the amplitude-frequency relation, independently of the engine.

    With X = a^2, W = w^2 the relation is quadratic in W:
    W = 1 + cX - 2 zeta^2 +- sqrt(D(X)), D = 4 zeta^4 - 4 zeta^2 (1 + cX) + F^2 / X.
    dW-/dX > 0 always; folds (dW/dX = 0) lie on W+, where 2 c sqrt(D) = 4 zeta^2 c + F^2/X^2.
    """

    def D(X: float) -> float:
        return 4 * ZETA**4 - 4 * ZETA**2 * (1 + C * X) + F**2 / X

    def h(X: float) -> float:
        return 2 * C * np.sqrt(D(X)) - 4 * ZETA**2 * C - F**2 / X**2

    X_top = brentq(D, 1e-3, 100.0, xtol=1e-15)  # maximum amplitude, D = 0
    grid = np.linspace(1e-2, X_top * (1 - 1e-12), 4001)
    vals = np.array([h(x) for x in grid])
    roots = [
        brentq(h, grid[i], grid[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps)
        for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    ]
    out = []
    for X in roots:
        W = 1 + C * X - 2 * ZETA**2 + np.sqrt(D(X))
        out.append((float(np.sqrt(W)), float(np.sqrt(X))))
    return sorted(out)


@pytest.fixture(scope="module")
def duffing_branch() -> ContinuationResult:
    w0 = 0.5
    return continue_branch(
        hb_residual,
        np.array([F / (1 - w0**2), 0.0]),
        w0,
        jacobian=hb_jacobian,
        stability=slow_flow_eigenvalues,
        p_max=2.0,
        ds_max=0.05,
    )


def test_reference_folds_are_two_and_satisfy_relation() -> None:
    folds = reference_folds()
    assert len(folds) == 2
    for w, a in folds:
        assert abs(amplitude_relation(a * a, w)) < 1e-13


def test_duffing_branch_reaches_bound_through_two_folds(duffing_branch) -> None:
    r = duffing_branch
    assert r.success, r.message
    assert "parameter bound" in r.message
    assert r.parameter[0] == pytest.approx(0.5)
    assert r.parameter[-1] == 2.0
    assert r.u.shape == (r.n_points, 2) and r.tangent.shape == (r.n_points, 3)
    np.testing.assert_allclose(np.linalg.norm(r.tangent, axis=1), 1.0, rtol=1e-12)
    # the parameter is not monotone along the branch: it went through the two folds
    assert np.any(np.diff(r.parameter) < 0) and np.any(np.diff(r.parameter) > 0)


def test_duffing_branch_points_satisfy_amplitude_relation(duffing_branch) -> None:
    a2 = np.sum(duffing_branch.u**2, axis=1)
    err = amplitude_relation(a2, duffing_branch.parameter)
    assert np.max(np.abs(err)) < 1e-9


def test_duffing_folds_match_reference(duffing_branch) -> None:
    ref = reference_folds()
    got = sorted((f.parameter, float(np.hypot(*f.u))) for f in duffing_branch.folds)
    assert len(got) == 2
    for (w, a), (w_ref, a_ref) in zip(got, ref, strict=True):
        assert w == pytest.approx(w_ref, rel=1e-6)
        assert a == pytest.approx(a_ref, rel=1e-6)
    # only folds: the stability changes coincide with them and are not reported twice
    assert {sp.kind for sp in duffing_branch.special_points} == {"fold"}


def test_duffing_stability_flips_exactly_at_folds(duffing_branch) -> None:
    r = duffing_branch
    stable = r.stable
    flips = np.flatnonzero(stable[1:] != stable[:-1])
    assert sorted(f.index for f in r.folds) == list(flips)
    i1, i2 = flips
    assert stable[: i1 + 1].all()  # lower (resonant-side) branch stable
    assert not stable[i1 + 1 : i2 + 1].any()  # middle branch unstable (saddles)
    assert stable[i2 + 1 :].all()  # upper-frequency outer branch stable
    # the located fold has a zero eigenvalue; the other one is the trace -2 zeta
    for f in r.folds:
        ev = np.sort(f.eigenvalues.real)
        assert abs(ev[1]) < 1e-6
        assert ev[0] == pytest.approx(-2 * ZETA, rel=1e-6)


def test_locate_fold_standalone_matches_reference(duffing_branch) -> None:
    ref = reference_folds()
    for f, (w_ref, a_ref) in zip(
        sorted(duffing_branch.folds, key=lambda s: s.parameter), ref, strict=True
    ):
        # start from a perturbed guess, so it is not simply returning its input
        sp = locate_fold(hb_residual, f.u * 1.02, f.parameter * 1.002, jacobian=hb_jacobian)
        assert sp.kind == "fold"
        assert sp.parameter == pytest.approx(w_ref, rel=1e-9)
        assert np.hypot(*sp.u) == pytest.approx(a_ref, rel=1e-8)


# ----------------------------------------------------------------------------------------
# closed-form fold
# ----------------------------------------------------------------------------------------
def parabola(u: np.ndarray, p: float) -> np.ndarray:
    return np.array([u[0] ** 2 + p - 1.0])


def parabola_jac(u: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([[2.0 * u[0]]]), np.array([1.0])


def test_simple_fold_closed_form() -> None:
    r = continue_branch(
        parabola, [-1.0], 0.0, jacobian=parabola_jac, direction=+1, p_min=-1.0, ds=0.05
    )
    assert r.success, r.message
    assert len(r.folds) == 1
    fold = r.folds[0]
    assert abs(fold.parameter - 1.0) < 1e-10
    assert abs(fold.u[0]) < 1e-10
    assert r.parameter[fold.index] < 1.0 and r.parameter[fold.index + 1] < 1.0
    assert r.u[fold.index, 0] < 0.0 < r.u[fold.index + 1, 0]
    # passed the fold and came back down to the lower bound on the other half
    assert r.parameter[-1] == -1.0
    assert r.u[-1, 0] == pytest.approx(np.sqrt(2.0), rel=1e-12)
    np.testing.assert_allclose(r.parameter, 1.0 - r.u[:, 0] ** 2, atol=1e-12)


def test_direction_minus_does_not_reach_fold() -> None:
    r = continue_branch(
        parabola, [-1.0], 0.0, jacobian=parabola_jac, direction=-1, p_min=-3.0, ds=0.05
    )
    assert r.success and r.parameter[-1] == -3.0
    assert np.all(np.diff(r.parameter) < 0)
    assert r.folds == []


def test_isola_closed_loop_detected() -> None:
    def circle(u: np.ndarray, p: float) -> np.ndarray:
        return np.array([u[0] ** 2 + p**2 - 1.0])

    r = continue_branch(circle, [-1.0], 0.0, ds=0.05, ds_max=0.1, max_steps=500)
    assert r.success
    assert "closed loop" in r.message
    assert r.n_steps < 150
    assert sorted(round(f.parameter, 8) for f in r.folds) == [-1.0, 1.0]


# ----------------------------------------------------------------------------------------
# finite-difference Jacobian
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("fd_method", ["central", "forward"])
def test_finite_difference_jacobian_gives_same_branch(duffing_branch, fd_method) -> None:
    w0 = 0.5
    r = continue_branch(
        hb_residual,
        np.array([F / (1 - w0**2), 0.0]),
        w0,
        stability=slow_flow_eigenvalues,
        p_max=2.0,
        ds_max=0.05,
        fd_method=fd_method,
    )
    assert r.success, r.message
    assert r.parameter[-1] == 2.0
    a2 = np.sum(r.u**2, axis=1)
    assert np.max(np.abs(amplitude_relation(a2, r.parameter))) < 1e-9
    assert abs(r.n_points - duffing_branch.n_points) <= 10
    assert len(r.folds) == 2
    for fd, an in zip(r.folds, duffing_branch.folds, strict=True):
        assert fd.parameter == pytest.approx(an.parameter, rel=1e-7)
        np.testing.assert_allclose(fd.u, an.u, rtol=1e-6)

    # the FD branch, interpolated onto the analytic one's arclength, coincides with it
    def arclength(res: ContinuationResult) -> np.ndarray:
        y = np.column_stack([res.u, res.parameter])
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(y, axis=0), axis=1))])

    s_fd, s_an = arclength(r), arclength(duffing_branch)
    s = s_an[s_an <= s_fd[-1]]
    for k in range(2):
        np.testing.assert_allclose(
            np.interp(s, s_fd, r.u[:, k]), duffing_branch.u[: s.size, k], atol=2e-3
        )


# ----------------------------------------------------------------------------------------
# partial branches
# ----------------------------------------------------------------------------------------
def line(u: np.ndarray, p: float) -> np.ndarray:
    return np.array([u[0] - 2.0 * p, u[1] + p * p])


@pytest.mark.parametrize("failure", ["nan", "raise"])
def test_unsolvable_residual_returns_partial_branch(failure) -> None:
    p_bad = 1.3

    def res(u: np.ndarray, p: float) -> np.ndarray:
        if p > p_bad:
            if failure == "raise":
                raise ValueError("model undefined here")
            return np.full(2, np.nan)
        return line(u, p)

    r = continue_branch(res, [0.0, 0.0], 0.0, ds=0.05, p_max=5.0)
    assert not r.success
    assert r.message.startswith("corrector failed at ds=")
    if failure == "raise":
        assert "model undefined here" in r.message
    else:
        assert "non-finite" in r.message
    assert r.n_points > 10
    assert np.all(r.parameter <= p_bad)
    assert r.parameter[-1] > p_bad - 1e-3
    np.testing.assert_allclose(r.u[:, 0], 2 * r.parameter, atol=1e-12)


def test_initial_correction_failure() -> None:
    r = continue_branch(lambda u, p: np.array([u[0] ** 2 + 1.0]), [0.3], 0.0)
    assert not r.success
    assert "initial correction" in r.message
    assert r.n_points == 0 and r.u.shape == (0, 1)


def test_keyboard_interrupt_in_progress_returns_partial_branch() -> None:
    seen = []

    def progress(step: int, p: float, u: np.ndarray) -> None:
        seen.append(step)
        if step == 5:
            raise KeyboardInterrupt

    r = continue_branch(line, [0.0, 0.0], 0.0, ds=0.05, p_max=5.0, progress=progress)
    assert not r.success
    assert r.message == "interrupted"
    assert seen == [0, 1, 2, 3, 4, 5]
    assert r.n_points == 6 and r.n_steps == 5
    np.testing.assert_allclose(r.u[:, 1], -(r.parameter**2), atol=1e-12)


def test_keyboard_interrupt_in_residual_returns_partial_branch() -> None:
    calls = {"n": 0}

    def res(u: np.ndarray, p: float) -> np.ndarray:
        calls["n"] += 1
        if p > 0.5:
            raise KeyboardInterrupt
        return line(u, p)

    r = continue_branch(res, [0.0, 0.0], 0.0, ds=0.05, p_max=5.0)
    assert not r.success and r.message == "interrupted"
    assert 3 <= r.n_points and np.all(r.parameter <= 0.5)


def test_u_bounds_stops_branch() -> None:
    r = continue_branch(line, [0.0, 0.0], 0.0, ds=0.05, p_max=5.0, u_bounds=lambda u: u[0] < 3.0)
    assert r.success and "u_bounds" in r.message
    assert np.all(r.u[:, 0] < 3.0) and r.u[-1, 0] > 3.0 - 0.3


# ----------------------------------------------------------------------------------------
# stability classification with synthetic spectra (functions of p only)
# ----------------------------------------------------------------------------------------
def trivial_branch(stability, kind, p_max=1.0):
    return continue_branch(
        lambda u, p: np.array([u[0] - p, u[1]]),
        [0.0, 0.0],
        0.0,
        jacobian=lambda u, p: (np.eye(2), np.array([-1.0, 0.0])),
        stability=stability,
        stability_kind=kind,
        ds=0.05,
        p_max=p_max,
    )


def test_period_doubling_located() -> None:
    p_pd = (-1.0 + np.sqrt(1.0 + 4 * 0.3 * 0.5)) / (2 * 0.3)  # -0.5 - p - 0.3 p^2 = -1

    def mult(u, p, ju):
        return np.array([-0.5 - p - 0.3 * p * p, 0.3])

    r = trivial_branch(mult, "discrete")
    assert [sp.kind for sp in r.special_points] == ["period-doubling"]
    assert r.special_points[0].parameter == pytest.approx(p_pd, abs=1e-6)
    np.testing.assert_allclose(r.special_points[0].eigenvalues[0], -1.0, atol=1e-6)
    assert r.stable[0] and not r.stable[-1]


def test_neimark_sacker_located() -> None:
    p_ns = np.sqrt(0.5)  # 0.6 + 0.8 p^2 = 1

    def mult(u, p, ju):
        rad = 0.6 + 0.8 * p * p
        return rad * np.exp(np.array([1j, -1j]) * (0.7 + 0.2 * p))

    r = trivial_branch(mult, "discrete")
    assert [sp.kind for sp in r.special_points] == ["neimark-sacker"]
    assert r.special_points[0].parameter == pytest.approx(p_ns, abs=1e-6)


def test_real_multiplier_through_plus_one_not_at_fold() -> None:
    def mult(u, p, ju):
        return np.array([0.2 + p * p * 1.25, -0.1])  # +1 at p = sqrt(0.64) = 0.8

    r = trivial_branch(mult, "discrete")
    assert [sp.kind for sp in r.special_points] == ["stability"]
    assert r.special_points[0].parameter == pytest.approx(0.8, abs=1e-6)
    assert r.folds == []


def test_collision_of_unstable_real_multipliers_is_not_an_event() -> None:
    # 2 +- sqrt(0.5 - p) (>= 1.29): two real unstable multipliers collide at p = 0.5 and
    # become a complex unstable pair; nothing crosses the unit circle
    def mult(u, p, ju):
        d = np.sqrt(complex(0.5 - p))
        return np.array([2.0 + d, 2.0 - d])

    r = trivial_branch(mult, "discrete")
    assert r.special_points == []
    assert not r.stable.any()


def test_hopf_and_real_crossing_continuous() -> None:
    def eig(u, p, ju):
        return np.array([complex(p - 0.3, 1.0), complex(p - 0.3, -1.0), p - 0.6, -2.0])

    r = trivial_branch(eig, "continuous")
    kinds = [(sp.kind, sp.parameter) for sp in r.special_points]
    assert [k for k, _ in kinds] == ["hopf", "stability"]
    assert kinds[0][1] == pytest.approx(0.3, abs=1e-6)
    assert kinds[1][1] == pytest.approx(0.6, abs=1e-6)
    assert r.stable[0] and not r.stable[-1]


def test_neutral_saddle_is_not_hopf() -> None:
    # real pair lambda_1 + lambda_2 changes sign at p = 0.5 without any stability change
    def eig(u, p, ju):
        return np.array([1.0, -0.5 - p])

    r = trivial_branch(eig, "continuous")
    assert r.special_points == []


# ----------------------------------------------------------------------------------------
# parameter bounds
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("direction,bound", [(+1, 1.2345), (-1, -0.789)])
def test_last_point_exactly_on_bound(direction, bound) -> None:
    kw = {"p_max": bound} if direction > 0 else {"p_min": bound}
    r = continue_branch(line, [0.0, 0.0], 0.0, ds=0.07, direction=direction, **kw)
    assert r.success and "parameter bound" in r.message
    assert r.parameter[-1] == bound
    assert np.all(r.parameter <= 1.2345) and np.all(r.parameter >= -0.789)
    np.testing.assert_allclose(r.u[-1], [2 * bound, -(bound**2)], atol=1e-12)


def test_max_steps_and_parameter_scale() -> None:
    r = continue_branch(line, [0.0, 0.0], 0.0, ds=0.01, ds_max=0.01, max_steps=7)
    assert r.success and r.message == "max_steps reached" and r.n_points == 8

    # arclength is measured in (u, p / scale): with a state that barely moves, a large
    # scale makes the parameter steps proportionally larger
    def flat(u: np.ndarray, p: float) -> np.ndarray:
        return np.array([u[0] - 0.01 * p, u[1]])

    kw = {"ds": 0.01, "ds_max": 0.01, "max_steps": 7}
    r1 = continue_branch(flat, [0.0, 0.0], 0.0, **kw)
    r2 = continue_branch(flat, [0.0, 0.0], 0.0, parameter_scale=100.0, **kw)
    assert r1.parameter[-1] == pytest.approx(0.07, rel=1e-3)
    assert r2.parameter[-1] == pytest.approx(7 * 0.01 * 100 / np.sqrt(2), rel=1e-3)
    np.testing.assert_allclose(np.linalg.norm(r2.tangent, axis=1), 1.0)


# ----------------------------------------------------------------------------------------
# one ContinuationOptions embedded in every method's options (issue 23 item 4)
# ----------------------------------------------------------------------------------------
def _method_options():
    from beamgyro.harmonic.rom import HarmonicOptions, harmonic_options
    from beamgyro.perturbation.response import PerturbationOptions, _options
    from beamgyro.shooting.branch_switching import SwitchOptions
    from beamgyro.shooting.flow import ShootingOptions, shooting_options

    return ((ShootingOptions, shooting_options), (HarmonicOptions, harmonic_options),
            (PerturbationOptions, lambda **kw: _options(None, kw)), (SwitchOptions, None))


def test_every_method_embeds_one_continuation_options_and_keeps_its_flat_names() -> None:
    import dataclasses

    from beamgyro.continuation import ContinuationOptions

    for cls, helper in _method_options():
        default = cls()
        assert isinstance(default.continuation, ContinuationOptions), cls
        names = cls.flat_continuation_names
        assert {"ds", "ds_min", "ds_max", "max_steps", "tol"} <= set(names), cls
        for name in names:  # the old attributes read the embedded settings
            assert getattr(default, name) == getattr(default.continuation, name)
        # the old keywords: constructor, dataclasses.replace and the options helper
        o = cls(ds=0.031, tol=1e-9)
        assert (o.continuation.ds, o.continuation.tol, o.ds) == (0.031, 1e-9, 0.031)
        assert o.continuation.ds_min == default.continuation.ds_min  # others untouched
        r = dataclasses.replace(o, ds_max=0.5)
        assert (r.continuation.ds, r.continuation.ds_max) == (0.031, 0.5)
        assert cls(continuation=o.continuation) == o
        if helper is not None:
            assert helper(ds=0.031, tol=1e-9) == o
        with pytest.raises(TypeError):
            cls(continuation={"ds": 0.1})


def test_method_defaults_are_unchanged() -> None:
    (sh, _), (hb, _), (pt, _), (sw, _) = _method_options()
    for cls in (sh, hb):
        c = cls().continuation
        assert (c.ds, c.ds_min, c.ds_max, c.max_steps, c.parameter_scale, c.tol,
                c.two_sided) == (None, 1e-6, None, 3000, None, 1e-10, True)
    c = pt().continuation
    assert (c.ds, c.ds_min, c.ds_max, c.max_steps, c.tol) == (0.01, 1e-9, 0.04, 4000, 1e-11)
    c = sw().continuation
    assert (c.ds, c.ds_min, c.ds_max, c.max_steps, c.parameter_scale, c.tol) == (
        1e-2, 1e-7, 5e-2, 500, 1.0, 1e-10)


def test_unknown_and_foreign_continuation_keywords_are_refused() -> None:
    from beamgyro.device import DeviceError
    from beamgyro.shooting.flow import shooting_options

    (_, _), (_, _), (pt, pt_helper), (_, _) = _method_options()
    with pytest.raises(DeviceError, match="two_sided"):
        pt_helper(two_sided=False)  # never a multiple-scales option
    with pytest.raises(TypeError):
        pt(parameter_scale=2.0)
    with pytest.raises(DeviceError, match="unknown shooting option"):
        shooting_options(ds_maximum=0.1)


def test_engine_keywords_fill_the_method_defaults_and_drive_the_engine() -> None:
    from beamgyro.continuation import ContinuationOptions

    kw = ContinuationOptions(max_steps=7).engine_keywords(0.02, 0.08, 3.0)
    assert kw == {"ds": 0.02, "ds_min": 1e-6, "ds_max": 0.08, "max_steps": 7, "tol": 1e-10,
                  "parameter_scale": 3.0}
    kw = ContinuationOptions(ds=0.05, ds_max=0.3, parameter_scale=1.0).engine_keywords(
        0.02, 0.08, 3.0)
    assert (kw["ds"], kw["ds_max"], kw["parameter_scale"]) == (0.05, 0.3, 1.0)
    res = continue_branch(hb_residual, [0.3, 0.0], 0.2, jacobian=hb_jacobian, p_max=2.0,
                          **ContinuationOptions(max_steps=5).engine_keywords(0.05, 0.1))
    assert res.n_steps == 5
