"""``python -m server.cli`` runs the ``alan`` CLI."""

import sys

from server.cli import main

sys.exit(main())
