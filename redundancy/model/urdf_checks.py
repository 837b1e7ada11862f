"""Structural checks of URDF text before Pinocchio parses it.

Pinocchio's parser (urdfdom) answers most malformed files with one line,
"does not contain a valid URDF model". These checks name what is wrong
instead: XML syntax (with the line), several roots, a link with two parents
(a closed loop), a joint naming a link that does not exist, a floating or
planar joint. They also rewrite ``continuous`` joints as unbounded
``revolute`` ones, so that every joint has one configuration variable (an
angle) and ``nq == nv``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from ..exceptions import RobotLoadError

#: Joint types the toolkit simulates; fixed joints are merged into their parent.
SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")

#: Position limit given to a continuous joint [rad] (a revolute joint needs one).
CONTINUOUS_LIMIT = 1.0e4


@dataclass
class CheckedUrdf:
    """URDF text that passed the checks, with what the checks learnt.

    Attributes:
        xml: The URDF text to give Pinocchio (continuous joints rewritten).
        name: The robot's name.
        root: The root link.
        parent_of: For each link, the joint whose child it is.
        children_of: For each link, the joints whose parent it is.
        continuous_joints: Joints that were ``continuous`` in the source.
    """

    xml: str
    name: str
    root: str
    parent_of: dict[str, str]
    children_of: dict[str, list[str]]
    continuous_joints: list[str] = field(default_factory=list)

    def leaf_links(self) -> list[str]:
        """Links that are the parent of no joint."""
        return [link for link, joints in self.children_of.items() if not joints]


def check_urdf(xml: str, source: str) -> CheckedUrdf:
    """Check the structure of URDF text and normalize its joints.

    Args:
        xml: The URDF text.
        source: Where it came from, for messages (a path, or "URDF string").

    Returns:
        The checked URDF.

    Raises:
        RobotLoadError: With a message naming the problem.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise RobotLoadError(f"{source}: malformed XML: {err}") from err
    if root.tag != "robot":
        raise RobotLoadError(f"{source}: the root element is <{root.tag}>, a URDF needs <robot>")
    links = [link.get("name") for link in root.findall("link")]
    if not links:
        raise RobotLoadError(f"{source}: the URDF has no <link>")
    if None in links:
        raise RobotLoadError(f"{source}: a <link> has no name attribute")
    children_of: dict[str, list[str]] = {link: [] for link in links}
    parent_of: dict[str, str] = {}
    continuous = []
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        parent, child = joint.find("parent"), joint.find("child")
        if name is None or parent is None or child is None:
            raise RobotLoadError(
                f"{source}: joint {name!r} needs a name, a <parent link=...> and a <child link=...>"
            )
        parent, child = parent.get("link"), child.get("link")
        for end in (parent, child):
            if end not in children_of:
                raise RobotLoadError(
                    f"{source}: joint {name!r} names link {end!r}, which does not exist; "
                    f"links: {', '.join(links)}"
                )
        if kind in ("floating", "planar"):
            raise RobotLoadError(
                f"{source}: joint {name!r} is {kind}: a floating or mobile base is not supported; "
                "the toolkit handles fixed-base serial arms (revolute and prismatic joints)"
            )
        if kind not in SUPPORTED_JOINTS:
            raise RobotLoadError(
                f"{source}: joint {name!r} has type {kind!r}; "
                f"supported: {', '.join(SUPPORTED_JOINTS)}"
            )
        if child in parent_of:
            raise RobotLoadError(
                f"{source}: link {child!r} is the child of both {parent_of[child]!r} and {name!r}: "
                "a closed kinematic loop, which URDF and this toolkit do not support"
            )
        parent_of[child] = name
        children_of[parent].append(name)
        if kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-CONTINUOUS_LIMIT))
            limit.set("upper", repr(CONTINUOUS_LIMIT))
            continuous.append(name)
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise RobotLoadError(
            f"{source}: a URDF needs exactly one root link (a link that is no joint's child); "
            f"found {len(roots)}: {', '.join(roots)}"
        )
    return CheckedUrdf(
        xml=ET.tostring(root, encoding="unicode"),
        name=root.get("name", "robot"),
        root=roots[0],
        parent_of=parent_of,
        children_of=children_of,
        continuous_joints=continuous,
    )
