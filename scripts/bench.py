"""Benchmark the closed loop against bare MuJoCo; the same as ``exo bench``.

Usage: python scripts/bench.py [--json] [--repeats N] [--steps N] [--workers N]
"""

import sys

from exo.tools import cli

if __name__ == "__main__":
    sys.exit(cli.main(["bench", *sys.argv[1:]]))
