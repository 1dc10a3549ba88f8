"""``python -m exo``: the ``exo`` command line."""

import sys

from exo import cli

sys.exit(cli.main())
