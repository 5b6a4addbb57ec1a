"""Names shared by the symbolic derivation and the numeric side of the ROM: the modal
integrals (Γ, Λ, Π, ... by the shape factors they integrate), the tip values, the rate axes
and the quadratic rate monomials (:mod:`beamgyro.rom.derive`, :mod:`beamgyro.rom.kinematics`,
:mod:`beamgyro.rom.numeric`)."""

from __future__ import annotations

__all__ = ["AXES", "OMEGA_PAIRS"]

AXES: tuple[str, str, str] = ("x", "y", "z")
"""Labels of the base-frame rotation-rate components."""

OMEGA_PAIRS: tuple[str, ...] = ("xx", "yy", "zz", "xy", "xz", "yz")
"""Labels of the quadratic rate monomials Ω̂_aΩ̂_b used by the ``*_terms`` dictionaries."""

# --------------------------------------------------------------------------------------------
# Modal-integral naming (shared with the derivation)
# --------------------------------------------------------------------------------------------
# A "factor" is (family, derivative) with family "psi" (drive) or "phi" (sense).
_QUADRATIC_NAMES = {
    (("psi", 0), ("psi", 0)): "Gamma",
    (("psi", 1), ("psi", 1)): "Gammap",
    (("psi", 2), ("psi", 2)): "Gammapp",
    (("phi", 0), ("phi", 0)): "Lambda",
    (("phi", 1), ("phi", 1)): "Lambdap",
    (("phi", 2), ("phi", 2)): "Lambdapp",
    (("psi", 0), ("phi", 0)): "Pi",
    (("psi", 1), ("phi", 1)): "Pip",
}
_LINEAR_NAMES = {
    (1, ("psi", 0)): "Xpsi",
    (1, ("phi", 0)): "Xphi",
    (0, ("psi", 1)): "Dpsi",
    (0, ("phi", 1)): "Dphi",
}
_TIP_NAMES = {("psi", 0): "psi1", ("psi", 1): "dpsi1", ("phi", 0): "phi1", ("phi", 1): "dphi1"}


