"""``python -m stewart_twin``: the same as the ``stewart-twin`` command."""

import sys

from stewart_twin.cli import main

sys.exit(main())
