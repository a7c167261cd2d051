"""``python -m triswerve`` runs the CLI."""

import sys

from triswerve.cli import main

sys.exit(main())
