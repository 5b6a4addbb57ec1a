"""``python -m beamgyro ARGS``: the command-line interface (as the ``beamgyro`` script)."""

from .cli import app

if __name__ == "__main__":  # pragma: no cover
    app(prog_name="beamgyro")
