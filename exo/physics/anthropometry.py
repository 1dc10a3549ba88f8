"""Body-segment parameters of the leg from anthropometric tables (``data/anthropometry.csv``).

For a subject of height H (m) and body mass M (kg), a segment has mass m = mass_frac*M,
length L = length_frac*H, its centre of mass com_frac*L from the proximal joint and the
sagittal moment of inertia m*(rg*L)^2 about that centre. Tables: ``winter`` (Winter 2009,
Dempster's data, the default) and ``deleva`` (de Leva 1996, male).

The foot is placed relative to the ankle joint: the sole lies an ankle height (0.039*H,
Winter's Fig. 4.1, used for both tables) below it. For ``winter`` the centre of mass lies
halfway along the ankle (LMAL) to second metatarsal line, which drops one ankle height over
the foot length; for ``deleva`` it lies com_frac of the heel-to-toe length from the heel,
the heel taken to be 0.2 foot lengths behind the ankle.
"""

import csv
import functools
import importlib.resources
import math
from typing import NamedTuple

DATA = importlib.resources.files("exo") / "data" / "anthropometry.csv"
TABLES = {"winter": "Winter2009_Dempster", "deleva": "deLeva1996_male"}
ROWS = {
    "winter": {"thigh": "thigh", "shank": "shank(leg)", "foot": "foot"},
    "deleva": {"thigh": "thigh", "shank": "shank", "foot": "foot"},
}
ANKLE_HEIGHT_FRACTION = 0.039  # of stature, Winter Fig. 4.1
HEEL_BEHIND_ANKLE = 0.2  # foot lengths, de Leva's heel-to-toe foot
LONGITUDINAL_RG = 0.15  # radius of gyration about the segment's long axis, of its length


class Segment(NamedTuple):
    """One segment in its own frame: proximal joint at the origin, x forward, z up."""

    mass: float  # kg
    length: float  # m, proximal joint to distal joint (foot: heel to toe)
    com_forward: float  # m, centre of mass ahead of the proximal joint
    com_up: float  # m, centre of mass above the proximal joint (negative: below)
    inertia: float  # kg m^2, sagittal, about the centre of mass
    inertia_long: float  # kg m^2, about the long axis (not used by planar motion)


class Leg(NamedTuple):
    """Thigh, shank and foot of one subject."""

    thigh: Segment
    shank: Segment
    foot: Segment
    ankle_height: float  # m, ankle joint above the sole


@functools.cache
def _table():
    with DATA.open() as handle:
        lines = [line for line in handle if not line.startswith("#")]
    return list(csv.DictReader(lines))


def _row(table, segment):
    model = TABLES[table]
    name = ROWS[table][segment]
    for row in _table():
        if row["model"] == model and row["segment"] == name:
            return row
    raise KeyError(f"{model} has no {name} row")


def _segment(table, name, height, mass, mass_scale):
    row = _row(table, name)
    segment_mass = float(row["mass_frac"]) * mass * mass_scale
    length = float(row["length_frac_H"]) * height
    com = float(row["com_frac_from_proximal"]) * length
    inertia = segment_mass * (float(row["rg_cm_frac"]) * length) ** 2
    inertia_long = segment_mass * (LONGITUDINAL_RG * length) ** 2
    return segment_mass, length, com, inertia, inertia_long


def leg(height=1.75, mass=75.0, table="winter", mass_scale=1.0):
    """The leg of a subject (height m, body mass kg); ``mass_scale`` scales every segment's
    mass and inertia (a heavier or lighter leg than the table's)."""
    if table not in TABLES:
        raise ValueError(f"anthropometric table '{table}' unknown; choose from {sorted(TABLES)}")
    ankle_height = ANKLE_HEIGHT_FRACTION * height
    thigh_mass, thigh_length, thigh_com, thigh_i, thigh_il = _segment(
        table, "thigh", height, mass, mass_scale
    )
    shank_mass, shank_length, shank_com, shank_i, shank_il = _segment(
        table, "shank", height, mass, mass_scale
    )
    foot_mass, foot_length, foot_com, foot_i, foot_il = _segment(
        table, "foot", height, mass, mass_scale
    )
    drop = 0.5 * ankle_height  # halfway down to the sole
    if table == "winter":  # along the ankle to second metatarsal line
        forward = math.sqrt(foot_com**2 - drop**2)
    else:  # along the heel-to-toe length
        forward = foot_com - HEEL_BEHIND_ANKLE * foot_length
    return Leg(
        thigh=Segment(thigh_mass, thigh_length, 0.0, -thigh_com, thigh_i, thigh_il),
        shank=Segment(shank_mass, shank_length, 0.0, -shank_com, shank_i, shank_il),
        foot=Segment(foot_mass, foot_length, forward, -drop, foot_i, foot_il),
        ankle_height=ankle_height,
    )
