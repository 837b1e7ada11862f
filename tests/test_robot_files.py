"""The user's robot files: xacro expanded to URDF, MuJoCo models (MJCF) read by Pinocchio.

Each format is checked against an independent description of the same arm: the
URDF a xacro file stands for (written by the generator, not by xacro), the
closed-form planar chain of ``test_dynamics`` for a hand-written MJCF.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import assert_close, random_state
from test_dynamics import PlanarBeamChain

from redundancy.cli.main import main
from redundancy.exceptions import RobotLoadError
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot
from redundancy.model.xacro_files import parse_xacro_args

TERMS = ("H", "c", "g", "b", "J", "Jd", "x", "xd")

#: A planar arm in xacro: one macro per link, properties, ``$(arg mass)`` and ``$(arg length)``.
XACRO_ARM = """<?xml version="1.0"?>
<robot name="xarm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="mass" default="10"/>
  <xacro:arg name="length" default="1"/>
  <xacro:property name="m" value="$(arg mass)"/>
  <xacro:property name="l" value="$(arg length)"/>
  <xacro:property name="thin" value="0.008"/>
  <xacro:macro name="beam" params="index parent">
    <link name="link${index}">
      <inertial>
        <origin xyz="${l/2} 0 0" rpy="0 0 0"/>
        <mass value="${m}"/>
        <inertia ixx="${thin}" ixy="0" ixz="0" iyy="${m*l*l/12}" iyz="0" izz="${m*l*l/12}"/>
      </inertial>
      MESH
    </link>
    <joint name="joint${index}" type="revolute">
      <parent link="${parent}"/>
      <child link="link${index}"/>
      <origin xyz="${0 if index == 1 else l} 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit effort="500" velocity="20" lower="${-2*pi}" upper="${2*pi}"/>
    </joint>
  </xacro:macro>
  <link name="base"/>
  <xacro:beam index="1" parent="base"/>
  <xacro:beam index="2" parent="link1"/>
  <xacro:beam index="3" parent="link2"/>
  <link name="ee"/>
  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="${l} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


def write_xacro(folder: Path, mesh: str = "", name: str = "arm.urdf.xacro") -> Path:
    file = folder / name
    file.write_text(XACRO_ARM.replace("MESH", mesh))
    return file


def vector(values) -> str:
    return ",".join(repr(float(v)) for v in values)


def inspect_json(capsys, *args: str) -> dict:
    status = main(["inspect", *args, "--json"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return json.loads(captured.out)


def inspect_error(capsys, *args: str) -> str:
    status = main(["inspect", "--q=0,0,0", *args])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    assert "Traceback" not in captured.err
    return captured.err


# --------------------------------------------------------------------------- xacro


def test_a_xacro_arm_gives_the_terms_of_the_urdf_it_stands_for(tmp_path, capsys, rng):
    xacro_file = write_xacro(tmp_path)
    urdf_file = tmp_path / "same.urdf"
    urdf_file.write_text(planar_arm_urdf([0.7] * 3, [8.0] * 3))
    for _ in range(5):
        q, qd = random_state(rng, 3)
        state = [f"--q={vector(q)}", f"--qd={vector(qd)}"]
        got = inspect_json(
            capsys, "--urdf", str(xacro_file), "--xacro-arg", "mass:=8", "--xacro-arg",
            "length:=0.7", *state,
        )  # fmt: skip
        expected = inspect_json(capsys, "--urdf", str(urdf_file), *state)
        for key in TERMS:
            assert_close(got[key], expected[key], tol=1e-10, what=key)
    assert got["robot"] == "arm"  # the file's name without .urdf.xacro


def test_the_xacro_namespace_alone_marks_a_xacro_file(tmp_path):
    file = write_xacro(tmp_path, name="arm.urdf")
    robot = load_robot(urdf=file, xacro_args={"mass": "3"})
    assert_close(robot.model.inertias[1].mass, 3.0)


def test_find_resolves_through_the_package_dirs_and_meshes_stay_confined(tmp_path):
    package = tmp_path / "packages" / "my_arm"
    (package / "meshes").mkdir(parents=True)
    trimesh.creation.box((0.1, 0.1, 0.1)).export(package / "meshes" / "beam.stl")
    mesh = '<visual><geometry><mesh filename="$(find my_arm)/meshes/beam.stl"/></geometry></visual>'
    folder = tmp_path / "description"
    folder.mkdir()
    file = write_xacro(folder, mesh)
    robot = load_robot(urdf=file, package_dirs=[str(tmp_path / "packages")])
    assert robot.visual_model.ngeoms == 3 and not robot.refused_meshes
    assert all(
        Path(g.meshPath) == (package / "meshes" / "beam.stl").resolve()
        for g in robot.visual_model.geometryObjects
    )
    # The package folder itself named as --package-dir resolves it too.
    assert load_robot(urdf=file, package_dirs=[str(package)]).visual_model.ngeoms == 3


def test_a_mesh_outside_the_allowed_folders_is_not_read_after_expansion(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    trimesh.creation.box((0.1, 0.1, 0.1)).export(outside / "secret.stl")
    folder = tmp_path / "description"
    folder.mkdir()
    mesh = f'<visual><geometry><mesh filename="{outside / "secret.stl"}"/></geometry></visual>'
    robot = load_robot(urdf=write_xacro(folder, mesh))
    assert robot.visual_model.ngeoms == 0
    assert {m.filename for m in robot.refused_meshes} == {str(outside / "secret.stl")}
    with pytest.raises(RobotLoadError, match="secret.stl.*--strict-meshes"):
        load_robot(urdf=write_xacro(folder, mesh), strict_meshes=True)


def test_a_package_that_does_not_resolve_is_named(tmp_path, capsys):
    mesh = '<visual><geometry><mesh filename="$(find ghost_pkg)/m.stl"/></geometry></visual>'
    file = write_xacro(tmp_path, mesh)
    err = inspect_error(capsys, "--urdf", str(file), "--package-dir", str(tmp_path))
    assert str(file) in err
    assert "$(find ghost_pkg): no package 'ghost_pkg'" in err and str(tmp_path) in err


def test_an_undefined_property_is_an_error_naming_the_xacro_file(tmp_path, capsys):
    file = tmp_path / "bad.urdf.xacro"
    file.write_text(XACRO_ARM.replace("MESH", "").replace("${m}", "${mass_of_link}"))
    err = inspect_error(capsys, "--urdf", str(file))
    assert f"{file}: xacro could not expand it" in err
    assert "mass_of_link" in err


def test_the_checks_of_a_urdf_hold_after_expansion(tmp_path, capsys):
    file = write_xacro(tmp_path)
    err = inspect_error(capsys, "--urdf", str(file), "--xacro-arg", "mass:=0")
    assert f"{file}: link 'link1'" in err and "mass 0.0 kg" in err
    file.write_text(
        XACRO_ARM.replace("MESH", "").replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>')
    )
    err = inspect_error(capsys, "--urdf", str(file))
    assert f"{file}: joint 'joint1' has a zero axis" in err


def test_xacro_args_are_name_value_pairs_for_a_xacro_file(tmp_path, capsys):
    assert parse_xacro_args(["a:=1", "b:=x:=y", "c:="]) == {"a": "1", "b": "x:=y", "c": ""}
    err = inspect_error(capsys, "--urdf", str(write_xacro(tmp_path)), "--xacro-arg", "mass=8")
    assert "--xacro-arg must be NAME:=VALUE" in err
    plain = tmp_path / "plain.urdf"
    plain.write_text(planar_arm_urdf([1, 1, 1], [1, 1, 1]))
    err = inspect_error(capsys, "--urdf", str(plain), "--xacro-arg", "mass:=8")
    assert "the file is not xacro" in err


# --------------------------------------------------------------------------- MJCF


def mjcf_chain(lengths, masses, plane: str = "xy", extra: str = "", root: str = "") -> str:
    """A planar chain of uniform beams in MJCF, written by hand (not by the toolkit)."""
    axis = {"xy": "0 0 1", "xz": "0 1 0"}[plane]
    body = f'<site name="tip" pos="{lengths[-1]} 0 0"/>'
    for i in reversed(range(len(lengths))):
        length, mass = lengths[i], masses[i]
        izz = mass * length**2 / 12.0
        pos = 0.0 if i == 0 else lengths[i - 1]
        inertia = f"{1e-4} {izz!r} {izz!r}"
        body = (
            f'<body name="b{i + 1}" pos="{pos!r} 0 0">'
            f'<joint name="q{i + 1}" type="hinge" axis="{axis}"/>'
            f'<inertial pos="{length / 2!r} 0 0" mass="{mass!r}" diaginertia="{inertia}"/>'
            f'<geom type="capsule" fromto="0 0 0 {length!r} 0 0" size="0.02" mass="0"/>'
            f"{body}</body>"
        )
    if root:
        body = f'<body name="base" pos="0 0 0">{root}<inertial pos="0 0 0" mass="1" ' \
            f'diaginertia="0.1 0.1 0.1"/>{body}</body>'  # fmt: skip
    return (
        '<mujoco model="hand_chain"><compiler angle="radian"/>'
        f"<worldbody>{body}</worldbody>{extra}</mujoco>"
    )


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_a_hand_written_mjcf_gives_the_closed_form_terms(tmp_path, capsys, rng, plane):
    lengths, masses = [0.9, 0.6, 0.4, 0.3], [7.0, 4.0, 2.5, 1.0]
    file = tmp_path / "chain.xml"
    file.write_text(mjcf_chain(lengths, masses, plane))
    oracle = PlanarBeamChain(lengths, masses, plane)
    # The oracle's beams have a zero inertia about their own axis; the file's 1e-4 kg m^2
    # about x is never excited by rotations about the joint axis.
    for _ in range(10):
        q, qd = random_state(rng, 4)
        report = inspect_json(
            capsys, "--mjcf", str(file), f"--q={vector(q)}",
            f"--qd={vector(qd)}",
        )  # fmt: skip
        c, g = oracle.c(q, qd), oracle.g(q)
        assert_close(report["H"], oracle.H(q), tol=1e-8, what="H")
        assert_close(report["c"], c, tol=1e-8, what="c")
        assert_close(report["g"], g, tol=1e-8, what="g")
        assert_close(report["J"], oracle.J(q), tol=1e-8, what="J")
        assert_close(report["Jd"], oracle.Jd(q, qd), tol=1e-8, what="Jd")
        assert_close(report["x"], oracle.x(q), tol=1e-8, what="x")
    assert report["frame"] == "tip"


def test_the_shipped_mjcf_is_the_shipped_urdf(rng):
    robots = Path(__file__).resolve().parents[1] / "robots"
    shipped = re.search(
        r'"redundancy.robots" = \[(.*)\]', (robots.parent / "pyproject.toml").read_text()
    )
    assert shipped is not None and '"*.xml"' in shipped.group(1)  # the wheel carries it
    robot, reference = load_robot(mjcf=robots / "planar_rrr.xml"), load_robot()
    assert robot.joint_names == reference.joint_names and robot.frame == "ee"
    assert robot.task == "planar" and np.allclose(robot.planar_axis, [0, 0, 1])
    for _ in range(50):
        q, qd = random_state(rng, 3)
        got, expected = robot.terms(q, qd), reference.terms(q, qd)
        for key in ("H", "c", "g", "J", "Jd", "x"):
            assert_close(getattr(got, key), getattr(expected, key), tol=1e-10, what=key)
    assert_close(robot.model.lowerPositionLimit, reference.model.lowerPositionLimit)
    assert robot.visual_model.ngeoms == 6  # its beams and joints, shown in the viewer


def test_a_free_joint_is_a_base_fixed_where_qpos0_puts_it(tmp_path, rng):
    file = tmp_path / "floating.xml"
    file.write_text(mjcf_chain([1, 1, 1], [10, 10, 10], root="<freejoint/>").replace(
        '<body name="base" pos="0 0 0">', '<body name="base" pos="0.5 0.2 0.3">'
    ))  # fmt: skip
    robot = load_robot(mjcf=file)
    assert robot.nv == 3 and robot.joint_names == ["q1", "q2", "q3"]
    assert any("free joint" in note and "fixed in the world" in note for note in robot.notes)
    assert_close(robot.joint_positions(np.zeros(3))[-1], [3.5, 0.2, 0.3])
    reference = load_robot()
    q, qd = random_state(rng, 3)
    assert_close(robot.terms(q, qd).H, reference.terms(q, qd).H, tol=1e-10)


def test_a_ball_joint_on_the_chain_is_refused(tmp_path, capsys):
    file = tmp_path / "ball.xml"
    file.write_text(mjcf_chain([1, 1, 1], [1, 1, 1]).replace('type="hinge" axis="0 0 1"/>'
                    '<inertial pos="0.5', 'type="ball"/><inertial pos="0.5', 1))  # fmt: skip
    err = inspect_error(capsys, "--mjcf", str(file))
    assert f"{file}: joint 'q1' (JointModelSpherical) is not a single revolute" in err


def test_equality_constraints_are_refused_tendons_and_actuators_noted(tmp_path, capsys):
    file = tmp_path / "coupled.xml"
    equality = '<equality><joint name="couple" joint1="q1" joint2="q2"/></equality>'
    file.write_text(mjcf_chain([1, 1, 1], [1, 1, 1], extra=equality))
    err = inspect_error(capsys, "--mjcf", str(file))
    assert "equality constraints (<joint> 'couple')" in err
    extra = (
        '<tendon><fixed name="t12"><joint joint="q1" coef="1"/></fixed></tendon>'
        '<actuator><motor joint="q1"/><position name="servo" joint="q2"/>'
        '<motor name="pull" tendon="t12"/></actuator>'
    )
    file.write_text(mjcf_chain([1, 1, 1], [1, 1, 1], extra=extra))
    notes = load_robot(mjcf=file).notes
    assert "tendons ignored (not in the dynamics): <fixed> 't12'" in notes
    assert any(
        n.startswith("actuators other than joint motors ignored") and
        "<position> 'servo'" in n and "<motor> 'pull'" in n for n in notes
    )  # fmt: skip


def test_mjcf_meshes_are_shown_when_inside_the_models_folder(tmp_path):
    (tmp_path / "model" / "meshes").mkdir(parents=True)
    trimesh.creation.box((0.2, 0.05, 0.05)).export(tmp_path / "model" / "meshes" / "beam.stl")
    trimesh.creation.box((0.2, 0.05, 0.05)).export(tmp_path / "secret.stl")
    file = tmp_path / "model" / "arm.xml"
    for name, shown in (("beam.stl", True), ("../../secret.stl", False)):
        assets = f'<asset><mesh name="beam" file="{name}"/></asset>'
        text = (
            mjcf_chain([1, 1, 1], [1, 1, 1])
            .replace(
                '<compiler angle="radian"/>', f'<compiler angle="radian" meshdir="meshes"/>{assets}'
            )
            .replace('type="capsule" fromto="0 0 0 1 0 0" size="0.02"', 'type="mesh" mesh="beam"')
        )
        file.write_text(text)
        robot = load_robot(mjcf=file)
        meshes = [g for g in robot.visual_model.geometryObjects if g.meshPath.endswith(".stl")]
        assert (len(meshes) == 3) == shown
        assert bool(robot.refused_meshes) == (not shown)
        if not shown:
            assert "secret.stl" in robot.refused_meshes[0].reason
            with pytest.raises(RobotLoadError, match="--strict-meshes"):
                load_robot(mjcf=file, strict_meshes=True)


def test_one_robot_source_at_a_time(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["inspect", "--q=0,0,0", "--urdf", "a.urdf", "--mjcf", "b.xml"])
    assert stop.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_sweep_workers_load_the_same_robot_from_a_xacro_or_mjcf_spec(tmp_path, rng):
    from redundancy.studies.sweep.robot import RobotSpec

    xacro_spec = RobotSpec.from_options(urdf=write_xacro(tmp_path), xacro_args={"mass": "4"})
    assert xacro_spec.urdf_xml is not None and 'value="4"' in xacro_spec.urdf_xml
    mjcf_file = tmp_path / "chain.xml"
    mjcf_file.write_text(mjcf_chain([1, 1, 1], [4, 4, 4]))
    mjcf_spec = RobotSpec.from_options(mjcf=str(mjcf_file))
    assert mjcf_spec.mjcf == str(mjcf_file.resolve()) and "mjcf_sha256" in mjcf_spec.identity()
    q, qd = random_state(rng, 3)
    for spec in (xacro_spec, mjcf_spec):
        fresh = load_robot(
            urdf=spec.urdf_xml, mjcf=spec.mjcf, package_dirs=list(spec.package_dirs)
        )  # as a worker in another process loads it
        assert_close(fresh.terms(q, qd).H, spec.load().terms(q, qd).H, tol=1e-12)
        assert_close(fresh.model.inertias[1].mass, 4.0)


def test_an_included_file_outside_the_models_folder_reads_no_mesh(tmp_path):
    (tmp_path / "model").mkdir()
    trimesh.creation.box((0.2, 0.05, 0.05)).export(tmp_path / "secret.stl")
    (tmp_path / "assets.xml").write_text(
        '<mujoco><asset><mesh name="beam" file="secret.stl"/></asset></mujoco>'
    )
    file = tmp_path / "model" / "arm.xml"
    file.write_text(
        mjcf_chain([1, 1, 1], [1, 1, 1]).replace(
            '<compiler angle="radian"/>',
            '<compiler angle="radian"/><include file="../assets.xml"/>',
        )
    )
    robot = load_robot(mjcf=file)
    assert robot.refused_meshes and "included file not read" in robot.refused_meshes[0].reason
    assert not any(g.meshPath.endswith(".stl") for g in robot.visual_model.geometryObjects)
