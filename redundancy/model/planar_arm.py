"""Generator of planar n-link arms (uniform beams) as URDF text.

The paper's arm (Ma 1996, section 3) is ``planar_arm_urdf([1, 1, 1], [10, 10, 10])``:
three revolute joints about z, links of length 1 m and mass 10 kg, each a
uniform beam with its centre of mass at l/2 and ``Izz = m l^2 / 12``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import InvalidInput
from ..inputs import real_vector

#: Joint axis and the rotation that lays a URDF cylinder (along local z) along x.
_PLANES = {
    "xy": np.array([0.0, 0.0, 1.0]),  # horizontal: gravity along -z gives no torque
    "xz": np.array([0.0, 1.0, 0.0]),  # vertical: gravity acts in the plane of motion
}

_COLOURS = [
    (0.85, 0.33, 0.10, 1.0),
    (0.00, 0.45, 0.74, 1.0),
    (0.47, 0.67, 0.19, 1.0),
    (0.49, 0.18, 0.56, 1.0),
    (0.93, 0.69, 0.13, 1.0),
    (0.30, 0.75, 0.93, 1.0),
]


def _translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return pose


def _cylinder_along_x(centre_x: float) -> np.ndarray:
    """Pose of a URDF cylinder (axis along its local z) lying along the link's x axis."""
    pose = np.array(
        [[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0, 0, 0, 1]]
    )
    pose[0, 3] = centre_x
    return pose


def planar_arm_urdf(
    lengths: Sequence[float],
    masses: Sequence[float],
    *,
    name: str = "planar_arm",
    plane: str = "xy",
    radius: float = 0.04,
    effort_limit: float = 500.0,
    velocity_limit: float = 20.0,
) -> str:
    """URDF text of a planar serial arm of uniform beams.

    Link ``i`` has length ``lengths[i]`` [m] and mass ``masses[i]`` [kg], its
    centre of mass at the middle and principal inertias ``Ixx = m r^2 / 2``,
    ``Iyy = Izz = m l^2 / 12`` [kg m^2] (a slender beam: only the inertia
    about the joint axis matters for the planar dynamics). Joint ``i`` is
    revolute, named ``joint{i}``, at the tip of link ``i - 1``. A fixed frame
    ``ee`` sits at the tip of the last link.

    Args:
        lengths: Link lengths [m], all positive.
        masses: Link masses [kg], all positive.
        name: Robot name.
        plane: ``"xy"`` (horizontal, joint axes along z, the paper's setting) or
            ``"xz"`` (vertical, joint axes along y, so gravity acts).
        radius: Radius of the visual cylinders [m].
        effort_limit: Nominal joint torque limit [N m] written in the URDF.
        velocity_limit: Nominal joint speed limit [rad/s] written in the URDF.

    Returns:
        The URDF as a string.

    Raises:
        RedundancyError: On lengths and masses of different sizes, an empty
            arm, a non-positive length or mass, or an unknown plane.
    """
    lengths, masses = _checked_links(lengths, masses)
    if not isinstance(plane, str) or plane not in _PLANES:
        raise InvalidInput(f"unknown plane {plane!r}; expected one of {sorted(_PLANES)}")
    import yourdfpy  # imported here: it loads trimesh, slow for every `import redundancy`
    from lxml import etree

    links = [yourdfpy.Link(name="base")]
    joints = []
    for i, (length, mass) in enumerate(zip(lengths, masses, strict=True), start=1):
        links.append(_beam_link(i, length, mass, radius))
        joints.append(
            yourdfpy.Joint(
                name=f"joint{i}",
                type="revolute",
                parent="base" if i == 1 else f"link{i - 1}",
                child=f"link{i}",
                origin=_translation(0.0 if i == 1 else lengths[i - 2]),
                axis=_PLANES[plane].copy(),
                limit=yourdfpy.Limit(
                    effort=effort_limit, velocity=velocity_limit, lower=-2 * np.pi, upper=2 * np.pi
                ),
            )
        )
    links.append(yourdfpy.Link(name="ee"))
    joints.append(
        yourdfpy.Joint(
            name="ee_joint",
            type="fixed",
            parent=f"link{len(lengths)}",
            child="ee",
            origin=_translation(lengths[-1]),
        )
    )
    robot = yourdfpy.URDF(robot=yourdfpy.Robot(name=name, links=links, joints=joints))
    tree = robot.write_xml()
    return etree.tostring(tree, pretty_print=True, encoding="unicode")


def _checked_links(
    lengths: Sequence[float], masses: Sequence[float]
) -> tuple[list[float], list[float]]:
    """The link lengths [m] and masses [kg] as lists, after checking them.

    Raises:
        RedundancyError: On lengths and masses of different sizes, an empty
            arm, or a non-finite or non-positive length or mass.
    """
    lengths = real_vector(lengths, "lengths", "m", finite=False).tolist()
    masses = real_vector(masses, "masses", "kg", finite=False).tolist()
    if len(lengths) != len(masses) or not lengths:
        raise InvalidInput(
            f"a planar arm needs as many masses as lengths (at least one); got "
            f"{len(lengths)} lengths and {len(masses)} masses"
        )
    if not all(np.isfinite(v) and v > 0 for v in lengths + masses):
        raise InvalidInput(
            f"link lengths and masses must be finite and positive; got lengths={lengths}, "
            f"masses={masses}"
        )
    return lengths, masses


def _beam_link(i: int, length: float, mass: float, radius: float):
    """Link ``link{i}``: a uniform beam of ``length`` [m] and ``mass`` [kg] along its x axis.

    Its centre of mass sits at ``length / 2``; it is drawn as a cylinder of
    ``radius`` [m] with a sphere of ``1.5 radius`` at the joint.

    Returns:
        The ``yourdfpy.Link``.
    """
    import yourdfpy

    beam = mass * length**2 / 12.0
    colour = yourdfpy.Material(
        name=f"colour{i}", color=yourdfpy.Color(rgba=np.array(_COLOURS[(i - 1) % 6]))
    )
    return yourdfpy.Link(
        name=f"link{i}",
        inertial=yourdfpy.Inertial(
            origin=_translation(length / 2.0),
            mass=mass,
            inertia=np.diag([mass * radius**2 / 2.0, beam, beam]),
        ),
        visuals=[
            yourdfpy.Visual(
                name=f"link{i}_beam",
                origin=_cylinder_along_x(length / 2.0),
                geometry=yourdfpy.Geometry(
                    cylinder=yourdfpy.Cylinder(radius=radius, length=length)
                ),
                material=colour,
            ),
            yourdfpy.Visual(
                name=f"link{i}_joint",
                origin=np.eye(4),
                geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=1.5 * radius)),
                material=colour,
            ),
        ],
    )
