"""``python -m exo``: the ``exo`` command line."""

import sys

from exo.tools import cli

sys.exit(cli.main())
