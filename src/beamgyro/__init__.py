"""beamgyro: design and nonlinear dynamics of cantilever beam - rigid body MEMS gyroscopes."""

__version__ = "0.1.0"
