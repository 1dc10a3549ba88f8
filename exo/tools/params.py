"""The ``--param`` grammar of ``exo tune`` and ``exo identify``: a scenario key and its range.

KEY=LOW:HIGH       the range in the key's units
KEY=LOW:HIGH:log   the same, searched on a log scale (LOW > 0)
KEY                the command's default range for the key, where it has one
"""

import math
from typing import NamedTuple

from exo.sim import scenario

GRAMMAR = "KEY=LOW:HIGH[:log]"


class Range(NamedTuple):
    """A scenario key's range, in the key's units."""

    key: str
    low: float
    high: float
    log: bool = False


def parse(text, default=None):
    """The Range of one ``--param`` text; ``default(key)`` gives a bare KEY's Range, or None
    where the key has no default range. Raises ScenarioError naming the key."""
    key, sep, bounds = (part.strip() for part in text.partition("="))
    if not key:
        raise scenario.ScenarioError(f"--param expects {GRAMMAR}, got '{text}'")
    if not sep:
        found = default(key) if default is not None else None
        if found is None:
            raise scenario.ScenarioError(f"--param {key}: no default range; give {key}=LOW:HIGH")
        return found
    parts = bounds.split(":")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise scenario.ScenarioError(f"--param {key}: expects {GRAMMAR}, got '{bounds}'")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise scenario.ScenarioError(
            f"--param {key}: bounds must be numbers, got '{bounds}'"
        ) from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise scenario.ScenarioError(
            f"--param {key}: bounds must be finite with LOW < HIGH, got '{bounds}'"
        )
    if len(parts) == 3 and low <= 0:
        raise scenario.ScenarioError(f"--param {key}: a log range needs LOW > 0, got '{bounds}'")
    return Range(key, low, high, len(parts) == 3)


def parse_all(texts, default=None):
    """The Ranges of ``--param`` texts, in order; a key named twice is an error."""
    ranges = []
    for text in texts:
        found = parse(text, default)
        if any(known.key == found.key for known in ranges):
            raise scenario.ScenarioError(f"--param {found.key}: named twice")
        ranges.append(found)
    return ranges
