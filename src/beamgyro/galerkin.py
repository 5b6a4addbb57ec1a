"""Deprecated: moved to :mod:`beamgyro.statics.galerkin` and :mod:`beamgyro.statics.convergence`
(docs/architecture.md); this path is removed in beamgyro 0.3."""

from beamgyro._core.deprecation import moved

__getattr__, __dir__ = moved(__name__, "beamgyro.statics.galerkin", {
    "GalerkinConvergence": "beamgyro.statics.convergence",
    "galerkin_convergence": "beamgyro.statics.convergence",
})
