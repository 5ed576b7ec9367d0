"""``python -m swingleg_pin`` runs the command line."""

from swingleg_pin.cli import main

raise SystemExit(main())
