"""The reduced-order model (ROM) of the gyroscope, built on :mod:`beamgyro.structure`.

* :mod:`.derive` (+ :mod:`.kinematics`, :mod:`.names`) — the sympy derivation of the N-mode
  equations from the energies;
* :mod:`.numeric` — modal integrals and matrix helpers (no sympy);
* :mod:`.coefficients` — the generated coefficient function (disk-cached) and its evaluation;
* :mod:`.imperfections` — the device's imperfections as ROM terms;
* :mod:`.reduced` — :class:`ReducedOrderModel`;
* :mod:`.linear` — the linearised ROM's steady harmonic response (the one formula) and
  :class:`~beamgyro.rom.linear.LinearPlant`, the linear 2-DOF gyroscope;
* :mod:`.build` — :func:`rom_at`, the one builder of the ROM at an operating point (cached);
* :mod:`.response` — the result types shared by every frequency-/force-response method.
"""
