"""Named suites of straight-line paths.

The paper does not give its start configurations and line directions, so the
toolkit defines its own (MATH.md). Start configurations are in radians.
"""

from __future__ import annotations

import numpy as np

from .exceptions import InvalidInput
from .study import PathSpec


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(float(v) for v in np.deg2rad(values))


#: The paper's arm (planar 3R, l = 1 m).
PAPER_SUITE = [
    PathSpec(
        "long_left",
        _deg(-30, 90, 60),
        (-1.0, 1.0),
        "1.88 m to the upper left from an elbow-up posture",
    ),
]

SUITES: dict[str, list[PathSpec]] = {"paper": PAPER_SUITE}

#: The suite used when a robot is given without one.
DEFAULT_SUITE = {"planar_rrr": "paper"}


def get_suite(name: str) -> list[PathSpec]:
    """A suite by name.

    Raises:
        InvalidInput: On an unknown name, listing the suites.
    """
    if name not in SUITES:
        raise InvalidInput(f"unknown suite {name!r}; available: {', '.join(SUITES)}")
    return SUITES[name]
