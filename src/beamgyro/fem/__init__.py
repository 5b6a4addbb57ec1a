"""3D finite-element cross-check of the 1D beam - rigid body model (scikit-fem).

``mesh`` (the solid, generated in code), ``elasticity`` (materials, stiffness and mass),
``modal`` (natural frequencies and mode classification), ``static`` (electrostatic equilibrium
and pull-in), ``refine`` (mesh refinement study, Richardson extrapolation). scikit-fem is
imported only when a mesh is built.
"""
