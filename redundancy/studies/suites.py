"""Named suites of straight-line paths.

The paper does not give its start configurations and line directions, so the
toolkit defines its own (docs/math.md). Start configurations are in radians; each
path is written below as a start posture [deg], a direction and a length, and
its goal is computed from them (:func:`ahead`), so the lengths are exact.

The ``paper`` suite, for the paper's arm (planar 3R, l = 1 m, 10 kg links,
bang-bang at 1 m/s^2, Kp = 200, Kv = 30, dt = 5 ms). What was seen on it
(``redundancy compare``; ``max_qd2`` and ``end_qd2`` in rad^2/s^2):

- Every line of 1.5 m or more makes ``torque_min`` whip: its ``max_qd2`` is
  19 (``long_left``) to 1400 (``reach_down``) times that of
  ``balanced_velocity``, and on ``climb`` it runs away (a joint passes
  100 rad/s at t = 2.31 s, reported as diverged). That is the paper's claim
  for long paths, and the suite's long lines were chosen to show it: torque
  minimization does not whip on every long line (from (-60, 120, -30) deg,
  1.5 m toward -x-y, its ``max_qd2`` stays near 4, on a par with the other
  laws). Near a whip the outcome is sensitive: from (60, -90, -60) deg along
  +x toward full reach, it whips at 1.5 m and not at 1.4 m, so such lines
  were left out; the suite's whips survive a 4 degree turn or a 7 % change
  of length of their line.
- ``short_cut`` shows a whip on a 1 m line too (4000 times): length is not
  the only trigger.
- ``up_right`` and ``nudge_left`` are short moves where ``torque_min``
  behaves like the others.
- ``balanced_velocity`` ends every path with ``end_qd2`` below 1e-4 and
  ``max_qd2`` below 2.2.
- ``balanced_accel`` leaves the joints moving: ``end_qd2`` about 0.11 on
  ``up_right`` (against 6e-6 for ``balanced_velocity``) and 0.02 on
  ``long_left`` (against 2e-5).

The total motion time of the suite is about 18 s, so the default
``redundancy compare`` (every law on every path) stays well under a minute.

The ``panda`` suite is :data:`redundancy.studies.suites_spatial.PANDA_SUITE`.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInput
from ..paths.spec import PathSpec
from .suites_spatial import PANDA_SUITE

#: Link lengths [m] of the paper's arm, for the goals of its suite.
PAPER_LINKS = (1.0, 1.0, 1.0)

#: Path length [m] from which a path of a suite counts as long.
LONG_PATH = 1.5


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(float(v) for v in np.deg2rad(values))


def tip(q_deg, links=PAPER_LINKS) -> np.ndarray:
    """End-effector (x, y) [m] of a planar chain at joint angles ``q_deg`` [deg].

    Args:
        q_deg: Joint angles [deg], one per link.
        links: Link lengths [m].
    """
    angles = np.cumsum(np.deg2rad(np.asarray(q_deg, dtype=float)))
    return np.array([np.dot(links, np.cos(angles)), np.dot(links, np.sin(angles))])


def ahead(q_deg, heading_deg: float, length: float, links=PAPER_LINKS) -> tuple[float, float]:
    """The goal ``length`` [m] away from the tip at ``q_deg`` [deg], heading ``heading_deg`` [deg].

    The heading is measured from +x toward +y (0 is +x, 90 is +y, 180 is -x).
    """
    heading = np.deg2rad(heading_deg)
    goal = tip(q_deg, links) + length * np.array([np.cos(heading), np.sin(heading)])
    return (float(goal[0]), float(goal[1]))


def _path(name: str, q_deg, heading_deg: float, length: float, description: str) -> PathSpec:
    return PathSpec(name, _deg(*q_deg), ahead(q_deg, heading_deg, length), description)


#: The paper's arm (planar 3R, l = 1 m). Long lines first, then the short ones.
PAPER_SUITE = [
    PathSpec(
        "long_left",
        _deg(-30, 90, 60),
        (-1.0, 1.0),
        "1.88 m to the left, slightly down (to (-1, 1) m), from the left-bent posture "
        "(-30, 90, 60) deg",
    ),
    _path(
        "reach_down",
        (0, 90, -90),
        -90,
        1.5,
        "1.5 m straight down (-y), from the zig-zag posture (0, 90, -90) deg",
    ),
    _path(
        "climb",
        (60, -90, -60),
        90,
        1.5,
        "1.5 m straight up (+y), from the right-bent posture (60, -90, -60) deg",
    ),
    _path(
        "rise_left",
        (-60, 120, -30),
        135,
        1.5,
        "1.5 m diagonally up-left (-x+y), from the folded posture (-60, 120, -30) deg",
    ),
    _path(
        "sweep",
        (20, 60, 60),
        -135,
        2.5,
        "2.5 m diagonally down-left (-x-y) across the workspace, from the left-bent posture "
        "(20, 60, 60) deg",
    ),
    _path(
        "short_cut",
        (-30, 90, 60),
        -45,
        1.0,
        "1.0 m diagonally down-right (+x-y), from the left-bent posture (-30, 90, 60) deg",
    ),
    _path(
        "up_right",
        (0, 90, -90),
        45,
        0.6,
        "0.6 m diagonally up-right (+x+y), from the zig-zag posture (0, 90, -90) deg",
    ),
    _path(
        "nudge_left",
        (60, -90, -60),
        180,
        0.6,
        "0.6 m to the left (-x), from the right-bent posture (60, -90, -60) deg",
    ),
]

#: Suites by name: the paper's arm's, and Franka Panda's (:mod:`redundancy.studies.suites_spatial`).
SUITES: dict[str, list[PathSpec]] = {"paper": PAPER_SUITE, "panda": PANDA_SUITE}

#: The suite used when a robot (by its name) is given without one.
DEFAULT_SUITE = {"planar_rrr": "paper", "panda": "panda"}


def get_suite(name: str) -> list[PathSpec]:
    """A suite by name.

    Raises:
        InvalidInput: On an unknown name, listing the suites.
    """
    if not isinstance(name, str) or name not in SUITES:
        raise InvalidInput(f"unknown suite {name!r}; available: {', '.join(SUITES)}")
    return SUITES[name]
