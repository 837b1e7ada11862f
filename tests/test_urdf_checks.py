"""URDF checks at load: joint limits, axes, loops beside the arm, mesh scales; mesh folders."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from redundancy.cli.main import main
from redundancy.exceptions import InvalidInput, RobotLoadError
from redundancy.model.robot import load_robot

INERTIA = "ixx='0.1' iyy='0.1' izz='0.1' ixy='0' ixz='0' iyz='0'"

TRIANGLE_STL = (
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 2 0\n"
    "endloop\nendfacet\nendsolid t\n"
)


def arm(limits: str = "lower='-3' upper='3'", axis: str = "0 0 1", extra: str = "") -> str:
    """world -j1-> a -j2-> b, a planar 2R arm; ``extra`` appended inside <robot>."""
    links = "".join(
        f"<link name='{name}'><inertial><origin xyz='0.5 0 0'/><mass value='1'/>"
        f"<inertia {INERTIA}/></inertial></link>"
        for name in ("a", "b")
    )
    joint_limits = {"j1": limits, "j2": "lower='-3' upper='3'"}
    joint_axes = {"j1": "0 0 1", "j2": axis}
    joints = "".join(
        f"<joint name='{name}' type='revolute'><parent link='{parent}'/><child link='{child}'/>"
        f"<origin xyz='1 0 0'/><axis xyz='{joint_axes[name]}'/>"
        f"<limit {joint_limits[name]} effort='10' velocity='1'/></joint>"
        for name, parent, child in (("j1", "world", "a"), ("j2", "a", "b"))
    )
    return f"<robot name='t'><link name='world'/>{links}{joints}{extra}</robot>"


@pytest.mark.parametrize(
    ("limits", "word"),
    [("lower='1' upper='-1'", "inverted"), ("lower='0.5' upper='0.5'", "equal")],
)
def test_inverted_or_equal_position_limits_are_refused_at_load(limits, word):
    lower, upper = re.findall(r"'([^']*)'", limits)
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            f"URDF string: joint 'j1' has {word} position limits "
            f'(<limit lower="{lower}" upper="{upper}">): lower must be below upper [rad]'
        ),
    ):
        load_robot(urdf=arm(limits))


def test_limits_left_out_or_both_zero_still_mean_no_limit():
    for limits in ("", "lower='0' upper='0'"):
        robot = load_robot(urdf=arm(limits))
        assert robot.nv == 2


def test_inverted_limits_exit_2_from_the_command_line(tmp_path, capsys):
    path = tmp_path / "inverted.urdf"
    path.write_text(arm("lower='1' upper='-1'"))
    assert main(["compare", "--urdf", str(path), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "joint 'j1' has inverted position limits" in err
    assert "Traceback" not in err


def test_an_axis_too_small_to_normalize_is_refused_not_a_linalg_error(tmp_path, capsys):
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            "URDF string: joint 'j2' has an axis of norm 1e-300 (<axis xyz=\"0 0 1e-300\">), "
            "below 1e-09: its direction is lost to rounding"
        ),
    ):
        load_robot(urdf=arm(axis="0 0 1e-300"))
    path = tmp_path / "tiny_axis.urdf"
    path.write_text(arm(axis="0 0 1e-300"))
    for argv in (["inspect", "--q=0.1,0.2"], ["compare", "--no-figures"]):
        assert main([*argv, "--urdf", str(path)]) == 2
        assert "has an axis of norm 1e-300" in capsys.readouterr().err
    assert load_robot(urdf=arm(axis="0 0 1e-3")).nv == 2  # small but normalizable: its direction


def test_an_axis_of_two_numbers_is_refused():
    with pytest.raises(RobotLoadError, match=r"joint 'j2' has an axis of 2 numbers"):
        load_robot(urdf=arm(axis="0 1"))


def test_a_closed_loop_beside_the_arm_is_refused():
    loop = (
        "<link name='A'/><link name='B'/>"
        "<joint name='ab' type='fixed'><parent link='A'/><child link='B'/></joint>"
        "<joint name='ba' type='fixed'><parent link='B'/><child link='A'/></joint>"
    )
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            "URDF string: links 'A', 'B' are not reached from the root 'world': they form a "
            "closed kinematic loop beside the arm"
        ),
    ):
        load_robot(urdf=arm(extra=loop))


def mesh_arm(folder: Path, scale: str) -> Path:
    (folder / "tri.stl").write_text(TRIANGLE_STL)
    visual = (
        f"<link name='tip'><visual><geometry><mesh filename='tri.stl' scale='{scale}'/>"
        "</geometry></visual></link>"
        "<joint name='fix' type='fixed'><parent link='b'/><child link='tip'/></joint>"
    )
    path = folder / "mesh_arm.urdf"
    path.write_text(arm(extra=visual))
    return path


@pytest.mark.parametrize("scale", ["1e308 1e308 1e308", "1e5 1 1", "0 1 1"])
def test_a_mesh_scale_that_would_put_infinities_in_the_page_is_refused(tmp_path, scale):
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            f"link 'tip': <mesh scale=\"{scale}\"> must be non-zero and at most 10000 in magnitude"
        ),
    ):
        load_robot(urdf=mesh_arm(tmp_path, scale))


def test_a_millimetre_mesh_scale_loads_with_its_vertices_scaled(tmp_path):
    robot = load_robot(urdf=mesh_arm(tmp_path, "0.001 0.001 0.001"))
    (mesh,) = [g for g in robot.visual_model.geometryObjects if g.meshPath.endswith("tri.stl")]
    vertices = mesh.geometry.vertices()
    assert abs(max(abs(v[1]) for v in vertices) - 0.002) < 1e-12  # 2 mm: the file's 2 scaled


# --------------------------------------------------------------------------- mesh folders


def test_a_single_folder_as_a_string_is_one_folder_not_its_characters(tmp_path):
    (tmp_path / "arm").mkdir()
    urdf = mesh_arm(tmp_path / "arm", "1 1 1")
    # A mesh outside the URDF's folder, named by its absolute path: readable only if "/" were
    # an allowed folder, as the characters of "/tmp..." would have made it.
    other = tmp_path / "other"
    other.mkdir()
    (other / "far.stl").write_text(TRIANGLE_STL)
    text = urdf.read_text().replace("filename='tri.stl'", f"filename='{other / 'far.stl'}'")
    urdf.write_text(text)
    robot = load_robot(urdf=urdf, package_dirs=str(tmp_path / "arm"))
    assert robot.package_dirs[0] == str(tmp_path / "arm")
    assert "/" not in robot.package_dirs
    assert [mesh.filename for mesh in robot.refused_meshes] == [str(other / "far.stl")]
    allowed = load_robot(urdf=urdf, package_dirs=other)  # a Path alone: one folder too
    assert allowed.refused_meshes == []


@pytest.mark.parametrize(
    ("package_dirs", "message"),
    [
        (3, "package_dirs must be a folder or a list of folders (str or pathlib.Path); got int 3"),
        (b"/tmp", "package_dirs must be a folder or a list of folders"),
        ([None], "package_dirs must hold folders (str or pathlib.Path); got NoneType None"),
        ("", "package_dirs: an empty folder name ('') would mean the working directory"),
        ("/nonexistent", "package_dirs: '/nonexistent': no such folder"),
    ],
)
def test_package_dirs_of_another_kind_are_refused(package_dirs, message):
    with pytest.raises(InvalidInput, match=re.escape(message)):
        load_robot(package_dirs=package_dirs)


@pytest.mark.parametrize(
    ("folder", "message"),
    [
        ("", "--package-dir: an empty folder name ('') would mean the working directory"),
        ("/nonexistent", "--package-dir: '/nonexistent': no such folder"),
    ],
)
def test_the_command_line_refuses_an_empty_or_missing_package_dir(folder, message, capsys):
    assert main(["inspect", "--package-dir", folder, "--q=0.1,0.2,0.3"]) == 2
    assert message in capsys.readouterr().err
