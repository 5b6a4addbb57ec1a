"""Bifurcation analysis beyond one-parameter branches: fold loci and cusps, continuation in
any operating-point field, the operating map (docs/bifurcation.md).

* :func:`fold_locus` — two-parameter continuation of the folds of the forced response
  (perturbation slow flow or shooting periodic orbits) with the minimally augmented system
  on the one continuation engine; cusps located by the normal-form test function;
* :func:`parameter_response` — a response continued in the rotation rate, a DC voltage or Q;
* :func:`operating_map` — regions of the (σ, V_AC) plane: single-valued, bistable, escape,
  pull-in, with the fold loci and the basin integrity of the safe attractor.
"""

from __future__ import annotations

from beamgyro.bifurcation.families import PARAMETERS, canonical_parameter, family
from beamgyro.bifurcation.fold_loci import (
    Cusp,
    FoldBranch,
    FoldLocusResult,
    fold_locus,
    parse_parameters,
)
from beamgyro.bifurcation.opmap import REGIONS, OperatingMapResult, operating_map
from beamgyro.bifurcation.parameter import OPERATING_PARAMETERS, parameter_response

__all__ = [
    "OPERATING_PARAMETERS",
    "REGIONS",
    "OperatingMapResult",
    "PARAMETERS",
    "Cusp",
    "FoldBranch",
    "FoldLocusResult",
    "canonical_parameter",
    "family",
    "fold_locus",
    "operating_map",
    "parameter_response",
    "parse_parameters",
]
