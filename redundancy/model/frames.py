"""Frames of a Pinocchio model by name, and the end-effector frame inferred from a URDF."""

from __future__ import annotations

import pinocchio as pin

from ..exceptions import RobotLoadError
from .urdf_checks import CheckedUrdf


def frame_index(model: pin.Model, name: str) -> int | None:
    """Index of the frame ``name`` in ``model.frames``: its link (BODY) frame if there is
    one, else the first frame of that name; None if there is none.

    A URDF may give a link and a fixed joint the same name (Unitree's z1:
    ``gripperStator``), where ``model.getFrameId(name)`` refuses to choose.
    """
    first = None
    for index, frame in enumerate(model.frames):
        if frame.name == name:
            if frame.type == pin.FrameType.BODY:
                return index
            first = index if first is None else first
    return first


def infer_frame(model: pin.Model, checked: CheckedUrdf, source: str, notes: list[str]) -> str:
    """The last frame of the only movable chain, or an error listing the candidates.

    One pass over the frames (a dict of link frames), so a URDF with tens of
    thousands of fixed dummy links loads in seconds.
    """
    bodies = {f.name: f.parentJoint for f in model.frames if f.type == pin.FrameType.BODY}
    chains: dict[int, list[str]] = {}
    for link in checked.leaf_links():
        if link in bodies:
            chains.setdefault(bodies[link], []).append(link)
    # A chain's joint is a tip if no other chain's joint lies beyond it (has it in its support).
    inner = {j for k in chains for j in model.supports[k] if j != k}
    tips = [j for j in chains if j not in inner]
    if len(tips) != 1:
        raise RobotLoadError(
            f"{source}: the robot is a tree with several end-effectors "
            f"({', '.join(sorted(link for j in tips for link in chains[j]))}); "
            "choose one with frame=... (--frame)"
        )
    leaves = set(chains[tips[0]])
    frame = next(
        f.name for f in reversed(model.frames) if f.parentJoint == tips[0] and f.name in leaves
    )
    notes.append(f"end-effector frame inferred as {frame!r} (the last frame of the chain)")
    return frame
