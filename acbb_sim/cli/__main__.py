"""``python -m acbb_sim.cli ARGS``: the ``acbb`` command."""

import sys

from .acbb import main

sys.exit(main())
