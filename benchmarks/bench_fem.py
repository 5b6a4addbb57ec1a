"""Benchmark: FE modal analysis of the thesis device at the report's accuracy vs plain baselines.

Run: ``python benchmarks/bench_fem.py [--level 1] [--count 8]``.

Ours: :func:`beamgyro.fem.modal.fem_modes` at the report's level (1: 27-node hexahedra,
the level whose Richardson error estimate is ≈ 0.1 %): mesh, vectorized assembly of K and M,
shift-invert Lanczos (``eigsh``, σ = 0), classification. Baselines in the same process, on the
same mesh: (a) skfem's own assembly (``asm(linear_elasticity(λ, μ))`` and a vector mass form,
81 × 81 Python-level form evaluations per matrix) with the same eigensolver; (b) our assembly
with ``eigsh`` in regular mode (``which="SM"``, no shift-invert) for the same modes, stopped
at ``--sm-maxiter`` iterations (it may not converge: then the time is a lower bound). The
frequencies of all paths are compared.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.sparse.linalg import ArpackNoConvergence, eigsh

from beamgyro.device import Device
from beamgyro.fem.elasticity import MaterialOptions, assemble
from beamgyro.fem.mesh import MeshOptions, build_mesh
from beamgyro.fem.modal import ModalOptions, fem_modes, solve_modes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=1)
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--sm-maxiter", type=int, default=300)
    args = ap.parse_args()
    dev = Device.thesis()
    fem_modes(dev, ModalOptions(MeshOptions(level=0), count=2))  # imports, first-call costs

    t0 = time.perf_counter()
    ours = fem_modes(dev, ModalOptions(MeshOptions(level=args.level), count=args.count))
    t_ours = time.perf_counter() - t0
    print(f"ours: level {args.level}, {ours.dofs} DOF, {ours.cells} cells: {t_ours:.2f} s; "
          f"drive {ours.drive_frequency_hz:.2f} Hz, sense {ours.sense_frequency_hz:.2f} Hz")

    solid = build_mesh(dev, MeshOptions(level=args.level))
    t0 = time.perf_counter()
    fast = assemble(dev, solid, MaterialOptions())
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = assemble(dev, solid, MaterialOptions(), assembly="skfem")
    t_skfem = time.perf_counter() - t0
    t0 = time.perf_counter()
    w2, _ = solve_modes(ref, args.count)
    t_eig = time.perf_counter() - t0
    f_ref = np.sqrt(w2) / (2 * np.pi)
    print(f"assembly: vectorized {t_fast:.2f} s, skfem forms {t_skfem:.2f} s "
          f"(ratio {t_skfem / t_fast:.1f}x); shift-invert eigsh {t_eig:.2f} s")
    print(f"baseline (a) skfem assembly + shift-invert: {t_skfem + t_eig:.2f} s "
          f"(ratio to ours {(t_skfem + t_eig) / t_ours:.1f}x); max |Δf|/f = "
          f"{np.max(np.abs(f_ref / ours.frequencies_hz - 1)):.1e}")

    k, m = fast.reduced()
    t0 = time.perf_counter()
    try:
        w2, _ = eigsh(k, k=args.count, M=m, which="SM", maxiter=args.sm_maxiter, tol=1e-10)
        f_sm = np.sort(np.sqrt(np.abs(w2))) / (2 * np.pi)
        note = f"max |Δf|/f = {np.max(np.abs(f_sm / ours.frequencies_hz - 1)):.1e}"
    except ArpackNoConvergence as exc:
        note = f"not converged after {args.sm_maxiter} iterations ({len(exc.eigenvalues)} " \
               "of the modes)"
    t_sm = time.perf_counter() - t0
    print(f"baseline (b) eigsh without shift-invert: {t_sm:.2f} s (ratio to our eigensolve "
          f"{t_sm / max(t_eig, 1e-9):.1f}x); {note}")


if __name__ == "__main__":
    main()
