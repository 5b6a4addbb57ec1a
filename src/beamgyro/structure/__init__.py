"""The exact linear structure of the beam-body gyroscope, from the device down.

* :mod:`.groups` — the nondimensional groups (κ, α, Δ, M̂, ê, Ĵ, β) of a device, per axis;
* :mod:`.equilibrium` — the exact static problem: compliance C(Ω), w_c (1 − w_c)² = C β V²;
* :mod:`.modes` — the exact uncoupled eigenproblem (Rayleigh beam + eccentric rigid body);
* :mod:`.validity` — the one validity check of an operating point (rotation limit, pull-in);
* :mod:`.contact` — the one contact criterion (the body's far edge reaching the gap).

Nothing here uses the reduced-order model: :mod:`beamgyro.rom` is built on this layer.
"""
