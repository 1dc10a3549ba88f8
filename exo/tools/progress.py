"""The progress bar of long commands (a sweep's runs, a study's trials), on stderr."""

import sys


def bar(total, done=0, unit="run"):
    """A tqdm bar of ``total`` items, ``done`` of them finished; silent (it prints nothing)
    when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(
        total=total, initial=done, unit=unit, file=sys.stderr, dynamic_ncols=True, disable=None
    )
