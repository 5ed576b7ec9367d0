"""Regenerate the committed URDFs in ``urdf/`` (``--check`` only compares)."""

import sys

from swingleg_pin.models.generator import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
