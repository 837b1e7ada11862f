"""One colour per law, shared by the browser viewer and the figures.

The colours are saturated and far apart in hue, so that a law stays
recognisable under shading in the 3D viewer and in print, and a screenshot can
be checked by hue. Known law names have a fixed colour; any other name gets a
palette colour chosen from a hash of its name, so it is the same in every run.
"""

from __future__ import annotations

import colorsys
import zlib
from collections.abc import Iterable

#: Palette, RGB in [0, 1], in order of preference: hues 25 degrees or more apart.
PALETTE: tuple[tuple[float, float, float], ...] = (
    (0.90, 0.30, 0.10),  # vermilion, hue 13
    (0.10, 0.35, 0.90),  # blue, hue 224
    (0.15, 0.70, 0.20),  # green, hue 125
    (0.60, 0.20, 0.80),  # purple, hue 280
    (0.95, 0.65, 0.05),  # amber, hue 40
    (0.05, 0.70, 0.80),  # cyan, hue 186
    (0.90, 0.15, 0.60),  # magenta, hue 324
    (0.50, 0.75, 0.05),  # lime, hue 81
)

#: Fixed colours of the toolkit's laws (names of ``redundancy.laws.LAWS``), indices into PALETTE.
LAW_COLOUR_INDEX: dict[str, int] = {
    "torque_min": 0,
    "velocity_min": 1,
    "balanced_velocity": 2,
    "balanced_accel": 3,
    "accel_min": 4,
    "torque_min_damped": 5,
    "weighted_torque_min": 6,
}

#: Colour [RGB in 0..1] of the desired path and other neutral elements.
PATH_COLOUR: tuple[float, float, float] = (0.15, 0.15, 0.15)


def law_colour(name: str) -> tuple[float, float, float]:
    """The colour of a law, RGB in [0, 1]: fixed for known laws, hashed from the name otherwise."""
    index = LAW_COLOUR_INDEX.get(name)
    if index is None:
        index = zlib.crc32(name.encode("utf-8")) % len(PALETTE)
    return PALETTE[index]


def law_colours(names: Iterable[str]) -> dict[str, tuple[float, float, float]]:
    """Colours of several laws shown together, each distinct while the palette lasts.

    Known laws keep their fixed colour; a name whose hashed colour is already
    taken gets the next free palette colour (so it may differ between figures
    that show different sets of laws).
    """
    names = list(dict.fromkeys(names))
    colours = {name: law_colour(name) for name in names if name in LAW_COLOUR_INDEX}
    for name in names:
        if name in colours:
            continue
        colour = law_colour(name)
        taken = set(colours.values())
        if colour in taken and len(taken) < len(PALETTE):
            start = PALETTE.index(colour)
            colour = next(
                PALETTE[(start + k) % len(PALETTE)]
                for k in range(len(PALETTE))
                if PALETTE[(start + k) % len(PALETTE)] not in taken
            )
        colours[name] = colour
    return {name: colours[name] for name in names}


def hex_colour(rgb: tuple[float, float, float]) -> str:
    """``#rrggbb`` of an RGB colour in [0, 1]."""
    return "#" + "".join(f"{round(255 * min(max(c, 0.0), 1.0)):02x}" for c in rgb)


def hue(rgb: tuple[float, float, float]) -> float:
    """Hue [degrees, 0..360) of an RGB colour in [0, 1]."""
    return 360.0 * colorsys.rgb_to_hsv(*rgb)[0]


__all__ = [
    "LAW_COLOUR_INDEX",
    "PALETTE",
    "PATH_COLOUR",
    "hex_colour",
    "hue",
    "law_colour",
    "law_colours",
]
