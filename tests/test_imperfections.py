"""Fabrication imperfections (issue 11 item 1): device table, ROM coupling terms, packed model.

References: the closed-form product of inertia of a parallelogram against a polygon (Green's
theorem) integration; the skew coupling against the strain-energy cross term integrated in SI
with scipy.quad; the coupled linear 2-DOF closed form for the sense response to drive motion
(quadrature from k_qp, bias from c_qp in phase with the Coriolis channel, linear in ζ); the
leak against the SI parallel-plate force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from beamgyro.device import Device, DeviceError
from beamgyro.rom.build import rom_at
from beamgyro.rom.imperfections import section_product_of_inertia


def _imperfect(**imp) -> Device:
    return Device.thesis().model_copy(update={"imperfections": imp})


def _polygon_product_of_inertia(pts: np.ndarray) -> float:
    """∫ y z dA of a simple polygon (vertices counter-clockwise) by Green's theorem."""
    y, z = pts[:, 0], pts[:, 1]
    y1, z1 = np.roll(y, -1), np.roll(z, -1)
    cross = y * z1 - y1 * z
    return float(np.sum(cross * (y * z1 + 2 * y * z + 2 * y1 * z1 + y1 * z)) / 24.0)


@pytest.mark.parametrize("deg", [-3.0, 0.1, 2.0, 7.5])
def test_sidewall_skew_product_of_inertia_is_that_of_the_parallelogram(deg):
    a, b, th = 10e-6, 12e-6, math.radians(deg)
    t = math.tan(th)
    pts = np.array([[-a / 2 - b / 2 * t, -b / 2], [a / 2 - b / 2 * t, -b / 2],
                    [a / 2 + b / 2 * t, b / 2], [-a / 2 + b / 2 * t, b / 2]])
    ref = _polygon_product_of_inertia(pts)
    assert section_product_of_inertia(a, b, th) == pytest.approx(ref, rel=1e-12)
    assert math.copysign(1.0, ref) == math.copysign(1.0, deg)  # y grows with z: I_yz > 0


def test_skew_coupling_equals_the_strain_energy_cross_term():
    dev = _imperfect(sidewall_skew="0.5 deg").model_copy(
        update={"electrodes": Device.thesis().electrodes.model_dump() | {"sense_gap": 3e-6}})
    rom = rom_at(dev, n_modes=2)
    perfect = rom_at(dev.model_copy(update={"imperfections": {}}), n_modes=2)
    kc = rom.stiffness - perfect.stiffness
    b, el, m = dev.beam, dev.electrodes, dev.material
    length, gw, gv = b.length, el.drive_gap, el.sense_gap
    iyz = math.tan(math.radians(0.5)) * b.width * b.thickness**3 / 12
    e0 = m.youngs_modulus * b.width * b.thickness**3 / 12 * gw**2 / length**3
    for i, psi in enumerate(rom.drive_shapes):
        for j, phi in enumerate(rom.sense_shapes):
            # U_cross = E I_yz ∫ w'' v'' dx with w = g_w q ψ(x/L), v = g_v p φ(x/L)
            def curvatures(x, psi=psi, phi=phi):
                return psi(x / length, 2) * phi(x / length, 2)

            integral = quad(curvatures, 0, length, limit=200)[0] / length**4
            dudqdp = m.youngs_modulus * iyz * gw * gv * integral
            assert kc[i, 2 + j] == pytest.approx(dudqdp / e0, rel=1e-9)  # q row: / E0
            assert kc[2 + j, i] == pytest.approx(dudqdp / e0 / (gv / gw) ** 2, rel=1e-9)
    assert kc[0, 2] > 0  # positive skew, positive curvature overlap of the first modes
    assert not kc[:2, :2].any() and not kc[2:, 2:].any()


def _sense_per_drive(dev: Device) -> tuple[complex, complex, dict]:
    """p/q of the ROM linearised about its static equilibrium, forced at the drive resonance,
    and the coupled 2-DOF closed form built from the ζ definitions (not from the ROM's
    coupling matrices)."""
    rom = rom_at(dev)
    perfect = rom_at(dev.model_copy(update={"imperfections": {}}))
    n = rom.n_dof
    s0 = rom.static_equilibrium_cached
    jac = rom.jacobian(0.0, np.concatenate([s0, np.zeros(n)]))  # drive_ac = 0 below
    om = perfect.groups.nondim_from_hz(perfect.effective_frequencies_hz()[0])
    b = np.zeros(2 * n)
    b[n:] = np.linalg.solve(rom.mass, rom.electrostatic_force(s0, 1.0, 0.0))  # AC direction
    x = np.linalg.solve(1j * om * np.eye(2 * n) - jac, b)
    ratio = x[1] / x[0]
    # closed form: M_pp p'' + C_pp p' + K_pp p = -(Ω G_pq + c_pq) q' - k_pq q, with the
    # DC-loaded diagonal stiffnesses of the perfect model and the symmetric couplings
    # c_qp = ζ_c √(c_q c_p), k_qp = ζ_k √(k_q k_p) in physical coordinates (Q = g_w q,
    # P = g_v p), i.e. c_pq = ζ_c √(c_q c_p) / r in the sense row
    imp = dev.imperfections
    r = dev.electrodes.sense_gap / dev.electrodes.drive_gap
    s00 = perfect.static_equilibrium((0.0, 0.0, 0.0))
    k00 = perfect.rate_stiffness((0, 0, 0)) - perfect.electrostatic_stiffness(
        s00, dev.operation.drive_dc, dev.operation.sense_dc)
    m0 = perfect.mass
    ke_p = perfect.electrostatic_stiffness(s0, dev.operation.drive_dc, dev.operation.sense_dc)
    c = perfect.damping
    c_pq = imp.damping_coupling * math.sqrt(c[0, 0] * c[1, 1]) / r
    k_pq = imp.stiffness_coupling * math.sqrt(k00[0, 0] * k00[1, 1]) / r
    k_pp = perfect.rate_stiffness()[1, 1] - ke_p[1, 1]
    z_pp = k_pp - om**2 * m0[1, 1] + 1j * om * c[1, 1]
    k0_pq = perfect.rate_stiffness()[1, 0] - ke_p[1, 0]  # the perfect structure's own terms
    m_pq = m0[1, 0]
    coriolis = 1j * om * perfect.rate_hat * perfect.gyroscopic[1, 0]
    closed = -(k_pq + k0_pq + 1j * om * c_pq + coriolis - om**2 * m_pq) / z_pp
    return ratio, closed, {"coriolis": -coriolis / z_pp}


def test_coupled_two_dof_sense_response_bias_and_quadrature_channels():
    base, closed0, parts = _sense_per_drive(Device.thesis())
    assert base == pytest.approx(closed0, rel=1e-9)
    assert base == pytest.approx(parts["coriolis"], rel=1e-9)  # perfect: the rate channel only
    for zeta in (1e-4, 2e-4):
        rc, cc, pc = _sense_per_drive(_imperfect(damping_coupling=zeta))
        rk, ck, pk = _sense_per_drive(_imperfect(stiffness_coupling=zeta))
        assert rc == pytest.approx(cc, rel=1e-9) and rk == pytest.approx(ck, rel=1e-9)
        # relative to the Coriolis (rate) channel of the same operating point
        bias = rc / pc["coriolis"] - 1  # damping coupling: in phase with the rate channel
        quad_ = rk / pk["coriolis"] - 1  # stiffness coupling: in quadrature with it
        assert abs(bias.imag) < 1e-9 * abs(bias.real)
        assert abs(quad_.real) < 1e-9 * abs(quad_.imag)
        if zeta == 1e-4:
            b1, q1 = bias, quad_
    assert bias == pytest.approx(2 * b1, rel=1e-9) and quad_ == pytest.approx(2 * q1, rel=1e-9)


def test_stiffness_coupling_is_zeta_of_the_symmetric_dimensional_pair():
    dev = _imperfect(stiffness_coupling=0.05).model_copy(
        update={"electrodes": Device.thesis().electrodes.model_dump() | {"sense_gap": 2.5e-6}})
    rom = rom_at(dev.with_operation(rotation_rate=0.0))
    r = 2.5 / 2.0
    perfect = rom_at(dev.model_copy(update={"imperfections": {}}).with_operation(
        rotation_rate=0.0))
    s0 = perfect.static_equilibrium_cached
    keff = perfect.rate_stiffness() - perfect.electrostatic_stiffness(s0, perfect.drive_dc,
                                                                      perfect.sense_dc)
    sym = np.diag([1.0, r**2]) @ (rom.rate_stiffness() - perfect.rate_stiffness())
    assert sym[0, 1] == pytest.approx(sym[1, 0], rel=1e-12)  # symmetric Lagrangian coupling
    assert sym[0, 1] / math.sqrt(keff[0, 0] * r**2 * keff[1, 1]) == pytest.approx(0.05, rel=1e-12)


def test_drive_force_leak_is_the_fraction_of_the_si_drive_force():
    dev = _imperfect(drive_force_leak=0.03).model_copy(
        update={"electrodes": Device.thesis().electrodes.model_dump() | {"sense_gap": 3e-6}})
    rom = rom_at(dev)
    s = np.array([0.05, 0.02])
    volts = 7.0
    el, b = dev.electrodes, dev.beam
    ei_w = dev.material.youngs_modulus * b.width * b.thickness**3 / 12
    wc = rom.gamma @ s[:1]
    force_z = el.permittivity * el.area * volts**2 / (2 * (el.drive_gap * (1 - wc)) ** 2)
    f = rom.electrostatic_force(s, volts, 0.0)
    scale = b.length**3 / ei_w
    assert f[0] == pytest.approx(force_z * rom.gamma[0] * scale / el.drive_gap, rel=1e-12)
    assert f[1] == pytest.approx(0.03 * force_z * rom.chi[0] * scale / el.sense_gap, rel=1e-12)
    # its stiffness is the derivative of the force
    h = 1e-7
    ds = rom.electrostatic_stiffness(s, volts, 0.0)
    fd = (rom.electrostatic_force(s + [h, 0], volts, 0.0)
          - rom.electrostatic_force(s - [h, 0], volts, 0.0)) / (2 * h)
    np.testing.assert_allclose(ds[:, 0], fd, rtol=1e-6)


def test_zero_imperfections_leave_the_rom_and_the_packed_model_unchanged():
    from beamgyro.numerics import packed as pk

    dev = Device.thesis()
    explicit = dev.model_copy(update={"imperfections": {"damping_coupling": 0.0,
                                                        "sidewall_skew": "0 deg"}})
    r0, r1 = rom_at(dev), rom_at(explicit)
    assert r1.coupling_stiffness is None and r1.drive_force_leak == 0.0
    for name in ("mass", "damping", "stiffness", "gyroscopic", "gamma", "chi"):
        np.testing.assert_array_equal(getattr(r0, name), getattr(r1, name))
    # damping is the thesis' diagonal m ω / Q, stiffness the derivation's
    np.testing.assert_array_equal(r0.damping,
                                  np.diag(np.diag(r0.mass) * r0.natural_omega / 400.0))
    np.testing.assert_array_equal(r0.rate_stiffness(), r1.rate_stiffness())
    p0, p1 = pk.pack(r0, 1.1), pk.pack(r1, 1.1)
    np.testing.assert_array_equal(p0, p1)
    assert p0[pk.P_LEAK] == 0.0 and pk.TRAILER.index("drive_force_leak") == 0


def test_packed_model_carries_the_imperfections():
    from beamgyro.numerics.equations import phase_rhs, rhs
    from beamgyro.numerics.packed import pack, unpack

    dev = _imperfect(damping_coupling=0.02, stiffness_coupling=0.003, sidewall_skew="0.2 deg",
                     drive_force_leak=0.05)
    for modes in (1, 2):
        rom = rom_at(dev, n_modes=modes)
        n = rom.n_dof
        p = pack(rom, 1.05)
        u = unpack(p)
        assert u["drive_force_leak"] == rom.drive_force_leak == 0.05
        np.testing.assert_allclose(u["damping"], rom.damping + rom.rate_hat * rom.gyroscopic)
        np.testing.assert_allclose(u["stiffness"], rom.rate_stiffness())
        x = np.random.default_rng(3).normal(scale=0.05, size=2 * n)
        ref = rom.rhs(0.4, x, 1.05)
        out = np.zeros((1, 2 * n))
        rhs(0.4, x, out, 0, p)
        np.testing.assert_allclose(out[0], ref, rtol=1e-11, atol=1e-13)
        phase_rhs(0.4 * 1.05, x, out, 0, p)
        np.testing.assert_allclose(out[0] * 1.05, ref, rtol=1e-11, atol=1e-13)


def test_device_table_round_trip_and_show(tmp_path):
    from typer.testing import CliRunner

    from beamgyro.cli import app

    dev = _imperfect(damping_coupling=-0.01, stiffness_coupling=0.002, sidewall_skew="0.1 deg",
                     drive_force_leak=0.5)
    assert dev.imperfections.sidewall_skew == pytest.approx(math.radians(0.1), rel=1e-14)
    path = dev.save_toml(tmp_path / "imp.toml")
    back = Device.from_toml(path)
    assert back.imperfections == dev.imperfections
    assert "[imperfections]" not in Device.thesis().to_toml()  # the perfect file is unchanged
    res = CliRunner().invoke(app, ["device", "show", "--device", str(path), "--json"])
    assert res.exit_code == 0, res.output
    import json

    shown = json.loads(res.stdout)["imperfections"]
    assert shown["sidewall_skew_deg"] == pytest.approx(0.1)
    assert shown["drive_force_leak"] == 0.5


@pytest.mark.parametrize(("imp", "expected"), [
    ({"damping_coupling": 1.0}, "imperfections.damping_coupling = 1: must satisfy"),
    ({"stiffness_coupling": -1.5}, "imperfections.stiffness_coupling = -1.5: must be >= -1"),
    ({"sidewall_skew": "12 deg"}, "imperfections.sidewall_skew = 0.20944 rad: must be <="),
    ({"sidewall_skew": "1 um"}, "imperfections.sidewall_skew = '1 um': wrong unit"),
    ({"drive_force_leak": 1.01}, "imperfections.drive_force_leak = 1.01: must be <= 1"),
    ({"drive_force_leak": "nan"}, "imperfections.drive_force_leak"),
    ({"leak": 0.1}, "imperfections.leak = 0.1: unknown key"),
])
def test_validation_messages(imp, expected):
    with pytest.raises(DeviceError) as exc:
        _imperfect(**imp)
    msg = str(exc.value)
    assert msg.startswith(expected), msg
    assert "\n" not in msg
