"""``python -m dp3_cp`` runs the ``dp3`` command line."""
import sys

from .cli.main import main

sys.exit(main())
