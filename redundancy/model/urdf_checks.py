"""Structural checks of URDF text before Pinocchio parses it.

Pinocchio's parser (urdfdom) answers most malformed files with one line,
"does not contain a valid URDF model". These checks name what is wrong
instead: XML syntax (with the line), several roots, a link with two parents
(a closed loop), links no path from the root reaches (a loop beside the
arm), a joint naming a link that does not exist, a floating or planar joint,
a zero or vanishing joint axis, inverted or equal position limits, a number
that is NaN, infinite or not a number at all (urdfdom reads some as 0), a
mesh scale beyond :data:`MAX_MESH_SCALE`, more movable joints than
:data:`MAX_MOVABLE_JOINTS`. They record mimic joints (the loader refuses
them on the chain), leave out empty fixed leaf links off the arm's end
(:func:`_prune_empty_leaves`: Pinocchio's parser takes a time quadratic in
the number of frames), and rewrite ``continuous`` joints as unbounded
``revolute`` ones, so that every joint has one configuration variable (an
angle) and ``nq == nv``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from ..exceptions import RobotLoadError

#: Joint types the toolkit simulates; fixed joints are merged into their parent.
SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")

#: Position limit given to a continuous joint [rad] (a revolute joint needs one).
CONTINUOUS_LIMIT = 1.0e4

#: Most movable joints a URDF may have: Pinocchio's data for n joints grows as n^3
#: (a 2,000-joint chain needs more memory than a machine has); arms have a few dozen.
MAX_MOVABLE_JOINTS = 200

#: Most links on one path from the root: Pinocchio's parser recurses once per link and
#: overflows the C stack (a segmentation fault) a little beyond 3,000.
MAX_DEPTH = 2500

#: Smallest norm of a joint axis: Pinocchio normalizes the axis by its squared norm,
#: which underflows to 0 for an axis of about 1e-160 (a joint that turns about nothing).
MIN_AXIS_NORM = 1e-9

#: Largest factor a ``<mesh scale>`` may apply: 1e4 turns millimetres into ten metres; a
#: scale near the largest double turns a mesh's vertices into infinities in the 3D page.
MAX_MESH_SCALE = 1e4

#: Numeric attributes checked to be finite numbers: (element path, attributes, unit).
_NUMBERS = {
    "link": (
        ("inertial/mass", ("value",), "kg"),
        ("inertial/inertia", ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), "kg m^2"),
        ("inertial/origin", ("xyz", "rpy"), "m, rad"),
        ("visual/geometry/mesh", ("scale",), ""),
        ("collision/geometry/mesh", ("scale",), ""),
    ),
    "joint": (
        ("origin", ("xyz", "rpy"), "m, rad"),
        ("axis", ("xyz",), ""),
        ("limit", ("lower", "upper", "effort", "velocity"), ""),
        ("mimic", ("multiplier", "offset"), ""),
    ),
}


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
        mimic_joints: Joints with a ``<mimic>``, joint -> the joint it mimics.
        pruned: Empty fixed leaf links left out of ``xml`` (see :func:`_prune_empty_leaves`).
    """

    xml: str
    name: str
    root: str
    parent_of: dict[str, str]
    children_of: dict[str, list[str]]
    continuous_joints: list[str] = field(default_factory=list)
    mimic_joints: dict[str, str] = field(default_factory=dict)
    pruned: list[str] = field(default_factory=list)

    def leaf_links(self) -> list[str]:
        """Links that are the parent of no joint."""
        return [link for link, joints in self.children_of.items() if not joints]


def check_urdf(xml: str, source: str, keep: str | None = None) -> CheckedUrdf:
    """Check the structure of URDF text and normalize its joints.

    Args:
        xml: The URDF text.
        source: Where it came from, for messages (a path, or "URDF string").
        keep: A link never left out (the end-effector frame asked for).

    Returns:
        The checked URDF.

    Raises:
        RobotLoadError: With a message naming the problem.
    """
    root, link_elements, links = _parsed_links(xml, source)
    children_of: dict[str, list[str]] = {link: [] for link in links}
    parent_of: dict[str, str] = {}
    joints: dict[str, ET.Element] = {}
    parent_link: dict[str, str] = {}
    continuous: list[str] = []
    mimic: dict[str, str] = {}
    movable = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    if len(movable) > MAX_MOVABLE_JOINTS:
        raise RobotLoadError(
            f"{source}: the URDF has {len(movable)} movable joints; the toolkit handles at most "
            f"{MAX_MOVABLE_JOINTS} (serial arms have a few dozen)"
        )
    for joint in root.findall("joint"):
        name, kind, parent, child = _checked_joint(joint, children_of, source)
        if child in parent_of:
            raise RobotLoadError(
                f"{source}: link {child!r} is the child of both {parent_of[child]!r} and {name!r}: "
                "a closed kinematic loop, which URDF and this toolkit do not support"
            )
        if kind != "fixed":
            _check_axis(joint, source)
            _check_position_limits(joint, kind, source)
        mimicked = _mimicked_joint(joint, name, source)
        if mimicked is not None:
            mimic[name] = mimicked
        parent_of[child] = name
        joints[name] = joint
        parent_link[name] = parent
        children_of[parent].append(name)
        if kind == "continuous":
            _bound_continuous(joint)
            continuous.append(name)
    tree_root = _tree_root(links, parent_of, children_of, source)
    pruned = _prune_empty_leaves(
        root,
        list(zip(links, link_elements, strict=True)),
        joints,
        parent_link,
        parent_of,
        children_of,
        keep,
    )
    return CheckedUrdf(
        xml=ET.tostring(root, encoding="unicode"),
        name=root.get("name", "robot"),
        root=tree_root,
        parent_of=parent_of,
        children_of=children_of,
        continuous_joints=continuous,
        mimic_joints=mimic,
        pruned=pruned,
    )


def _parsed_links(xml: str, source: str) -> tuple[ET.Element, list[ET.Element], list[str]]:
    """The ``<robot>`` element, its ``<link>`` elements and their names, each link checked.

    Raises:
        RobotLoadError: On malformed XML, another root element, no link, a link
            without a name, a non-finite number or a bad mesh scale.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise RobotLoadError(f"{source}: malformed XML: {err}") from err
    if root.tag != "robot":
        raise RobotLoadError(f"{source}: the root element is <{root.tag}>, a URDF needs <robot>")
    link_elements = root.findall("link")
    names = [link.get("name") for link in link_elements]
    if not names:
        raise RobotLoadError(f"{source}: the URDF has no <link>")
    links = [name for name in names if name is not None]
    if len(links) < len(names):
        raise RobotLoadError(f"{source}: a <link> has no name attribute")
    for link in link_elements:
        _check_numbers(link, "link", source)
        _check_mesh_scales(link, source)
    return root, link_elements, links


def _checked_joint(
    joint: ET.Element, children_of: dict[str, list[str]], source: str
) -> tuple[str, str, str, str]:
    """A joint's name, type, parent and child link (one of ``children_of``'s keys).

    Raises:
        RobotLoadError: On a missing name, parent or child, an unknown link, a
            floating, planar or unsupported type, or a non-finite number.
    """
    _check_numbers(joint, "joint", source)
    name, kind = joint.get("name"), joint.get("type")
    parent_element, child_element = joint.find("parent"), joint.find("child")
    if name is None or parent_element is None or child_element is None:
        raise RobotLoadError(
            f"{source}: joint {name!r} needs a name, a <parent link=...> and a <child link=...>"
        )
    ends = []
    for end in (parent_element.get("link"), child_element.get("link")):
        if end is None or end not in children_of:
            raise RobotLoadError(
                f"{source}: joint {name!r} names link {end!r}, which does not exist; "
                f"links: {', '.join(children_of)}"
            )
        ends.append(end)
    if kind in ("floating", "planar"):
        raise RobotLoadError(
            f"{source}: joint {name!r} is {kind}: a floating or mobile base is not supported; "
            "the toolkit handles fixed-base serial arms (revolute and prismatic joints)"
        )
    if kind not in SUPPORTED_JOINTS:
        raise RobotLoadError(
            f"{source}: joint {name!r} has type {kind!r}; supported: {', '.join(SUPPORTED_JOINTS)}"
        )
    return name, kind, ends[0], ends[1]


def _mimicked_joint(joint: ET.Element, name: str, source: str) -> str | None:
    """The joint that ``joint`` (named ``name``) mimics, or None if it has no ``<mimic>``."""
    mimic_element = joint.find("mimic")
    if mimic_element is None:
        return None
    mimicked = mimic_element.get("joint")
    if mimicked is None:
        raise RobotLoadError(
            f"{source}: joint {name!r} has a <mimic> without the joint it mimics; "
            'give <mimic joint="NAME">'
        )
    return mimicked


def _bound_continuous(joint: ET.Element) -> None:
    """Make a continuous joint revolute within +-CONTINUOUS_LIMIT [rad], in place."""
    joint.set("type", "revolute")
    limit = joint.find("limit")
    if limit is None:
        limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
    limit.set("lower", repr(-CONTINUOUS_LIMIT))
    limit.set("upper", repr(CONTINUOUS_LIMIT))


def _tree_root(
    links: list[str], parent_of: dict[str, str], children_of: dict[str, list[str]], source: str
) -> str:
    """The one root link of a tree of links, connected and at most MAX_DEPTH deep.

    Raises:
        RobotLoadError: On no root or several, a link off the tree, or a tree too deep.
    """
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise RobotLoadError(
            f"{source}: a URDF needs exactly one root link (a link that is no joint's child); "
            f"found {len(roots)}: {', '.join(roots)}"
        )
    child_of = {joint: link for link, joint in parent_of.items()}
    _check_connected(roots[0], links, children_of, child_of, source)
    depth = _depth(roots[0], children_of, child_of)
    if depth > MAX_DEPTH:
        raise RobotLoadError(
            f"{source}: the URDF is {depth} links deep (from the root {roots[0]!r}); the "
            f"toolkit reads at most {MAX_DEPTH} links on one path (merge fixed dummy links)"
        )
    return roots[0]


def _prune_empty_leaves(
    root: ET.Element,
    links: list[tuple[str, ET.Element]],
    joints: dict[str, ET.Element],
    parent_link: dict[str, str],
    parent_of: dict[str, str],
    children_of: dict[str, list[str]],
    keep: str | None,
) -> list[str]:
    """Remove the fixed leaf links with no inertial, visual or collision that hang off a
    link with a movable joint below it (sensor or marker frames on the arm's inner links).

    They carry nothing the dynamics or the 3D page use, and cannot be the end of the
    arm; the leaves at the arm's end stay (end-effector candidates), and so does ``keep``.
    Pinocchio's URDF parser takes a time quadratic in the number of frames (16,000
    frames: 8 s), so 10,000 such links would otherwise take most of the loading time.

    Args:
        root: The URDF's ``<robot>`` element (the links and joints removed from it).
        links: Every link, ``(name, element)``, in file order.
        joints: Every joint by name.
        parent_link: For each joint, its parent link.
        parent_of: For each link, the joint whose child it is.
        children_of: For each link, the joints whose parent it is.
        keep: A link never left out.

    Returns:
        The names of the links removed (``parent_of`` and ``children_of`` updated).
    """
    moving_below: set[str] = set()
    for name, element in joints.items():
        if element.get("type") != "fixed":
            above = parent_link[name]
            while above not in moving_below:
                moving_below.add(above)
                if above not in parent_of:
                    break
                above = parent_link[parent_of[above]]
    pruned = []
    for name, link in links:
        joint = parent_of.get(name)
        if (
            name == keep
            or joint is None
            or children_of[name]
            or joints[joint].get("type") != "fixed"
            or parent_link[joint] not in moving_below
            or any(link.find(tag) is not None for tag in ("inertial", "visual", "collision"))
        ):
            continue
        root.remove(link)
        root.remove(joints[joint])
        children_of[parent_link[joint]].remove(joint)
        del children_of[name], parent_of[name]
        pruned.append(name)
    return pruned


def _check_axis(joint: ET.Element, source: str) -> None:
    """A movable joint's axis has three entries and a norm of at least :data:`MIN_AXIS_NORM`.

    Raises:
        RobotLoadError: Naming the joint and the axis.
    """
    axis = joint.find("axis")
    xyz = axis.get("xyz") if axis is not None else None
    if xyz is None:
        return  # URDF's default axis, (1, 0, 0)
    values = [float(v) for v in xyz.split()]  # finite numbers: checked by _check_numbers
    name = joint.get("name")
    if len(values) != 3:
        raise RobotLoadError(
            f'{source}: joint {name!r} has an axis of {len(values)} numbers (<axis xyz="{xyz}">); '
            'give three, e.g. xyz="0 0 1"'
        )
    if not any(values):
        raise RobotLoadError(
            f'{source}: joint {name!r} has a zero axis (<axis xyz="{xyz}">); '
            'a revolute or prismatic joint needs a non-zero axis, e.g. xyz="0 0 1"'
        )
    norm = math.hypot(*values)
    if norm < MIN_AXIS_NORM:
        raise RobotLoadError(
            f'{source}: joint {name!r} has an axis of norm {norm:.3g} (<axis xyz="{xyz}">), '
            f"below {MIN_AXIS_NORM:g}: its direction is lost to rounding; give a unit axis, "
            'e.g. xyz="0 0 1"'
        )


def _check_position_limits(joint: ET.Element, kind: str, source: str) -> None:
    """A revolute or prismatic joint's ``<limit lower upper>`` has ``lower < upper``.

    Both absent (or both 0, urdfdom's default) means no position limit, as
    :func:`redundancy.model.limits.joint_limits` reads it.

    Raises:
        RobotLoadError: Naming the joint and its limits.
    """
    limit = joint.find("limit")
    if kind == "continuous" or limit is None:
        return
    lower, upper = (float(limit.get(end, "0")) for end in ("lower", "upper"))
    if lower == upper == 0.0 or lower < upper:
        return
    unit = "m" if kind == "prismatic" else "rad"
    word = "equal" if lower == upper else "inverted"
    raise RobotLoadError(
        f"{source}: joint {joint.get('name')!r} has {word} position limits "
        f'(<limit lower="{limit.get("lower", "0")}" upper="{limit.get("upper", "0")}">): '
        f"lower must be below upper [{unit}]; give the joint's range, or leave both out "
        "for no limit"
    )


def _check_mesh_scales(link: ET.Element, source: str) -> None:
    """Every ``<mesh scale>`` of a link's visuals and collisions is at most
    :data:`MAX_MESH_SCALE` in magnitude and not 0 (finiteness: :func:`_check_numbers`).

    Raises:
        RobotLoadError: Naming the link and the scale.
    """
    for path in ("visual/geometry/mesh", "collision/geometry/mesh"):
        for mesh in link.findall(path):
            text = mesh.get("scale")
            if text is None:
                continue
            values = [abs(float(v)) for v in text.split()]
            if values and 0.0 < min(values) and max(values) <= MAX_MESH_SCALE:
                continue
            raise RobotLoadError(
                f'{source}: link {link.get("name")!r}: <mesh scale="{text}"> must be non-zero '
                f"and at most {MAX_MESH_SCALE:g} in magnitude (1 for a mesh in metres, 0.001 "
                "for one in millimetres)"
            )


def _check_connected(
    root: str,
    links: list[str],
    children_of: dict[str, list[str]],
    child_of: dict[str, str],
    source: str,
) -> None:
    """Every link hangs from ``root``: one that no path from the root reaches lies on a
    closed loop beside the arm (A -> B -> A), or hangs from one.

    Raises:
        RobotLoadError: Naming the links not reached.
    """
    reached, stack = {root}, [root]
    while stack:
        for joint in children_of[stack.pop()]:
            if child_of[joint] not in reached:
                reached.add(child_of[joint])
                stack.append(child_of[joint])
    detached = [link for link in links if link not in reached]
    if detached:
        raise RobotLoadError(
            f"{source}: links {', '.join(map(repr, detached))} are not reached from the root "
            f"{root!r}: they form a closed kinematic loop beside the arm (each the child of "
            "another), which URDF and this toolkit do not support"
        )


def _depth(root: str, children_of: dict[str, list[str]], child_of: dict[str, str]) -> int:
    """The most links on one path from ``root`` (iterative: no recursion limit)."""
    deepest, stack = 0, [(root, 1)]
    while stack:
        link, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child_of[joint], depth + 1) for joint in children_of[link])
    return deepest


def _check_numbers(element: ET.Element, kind: str, source: str) -> None:
    """Every numeric attribute of a link or joint is a finite number.

    Raises:
        RobotLoadError: Naming the element, the attribute and its value (NaN as NaN).
    """
    for path, attributes, unit in _NUMBERS[kind]:
        for sub in element.findall(path):
            for attribute in attributes:
                text = sub.get(attribute)
                if text is None:
                    continue
                try:
                    values = [float(v) for v in text.split()]
                except ValueError:
                    values = None
                if values is not None and all(math.isfinite(v) for v in values):
                    continue
                what = (
                    "not a number"
                    if values is None
                    else ("NaN" if any(math.isnan(v) for v in values) else "infinite")
                )
                raise RobotLoadError(
                    f"{source}: {kind} {element.get('name')!r}: <{path.split('/')[-1]} "
                    f'{attribute}="{text}"> is {what}; give finite numbers'
                    + (f" [{unit}]" if unit else "")
                )
