"""Which mesh files a URDF may make the loader read: each kind of name, each root."""

from __future__ import annotations

from pathlib import Path

import pytest

from redundancy.exceptions import RobotLoadError
from redundancy.model.mesh_paths import (
    ROBOT_DATA_PACKAGE,
    allowed_mesh_roots,
    confine_meshes,
    resolve_mesh,
)
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import load_robot


@pytest.fixture
def tree(tmp_path) -> Path:
    """tmp/pkg/urdf/ (the URDF's folder), tmp/pkg/meshes/arm.stl, tmp/elsewhere/other.stl."""
    for folder in ("pkg/urdf", "pkg/meshes", "elsewhere"):
        (tmp_path / folder).mkdir(parents=True)
    for mesh in ("pkg/meshes/arm.stl", "pkg/urdf/near.stl", "elsewhere/other.stl"):
        (tmp_path / mesh).write_bytes(b"solid x\nendsolid x\n")
    return tmp_path


def test_the_urdfs_folder_and_the_given_folders_are_the_roots(tree):
    urdf = tree / "pkg" / "urdf" / "arm.urdf"
    roots = allowed_mesh_roots(urdf, [str(tree / "pkg")], [str(tree / "share")])
    assert roots == [tree / "pkg" / "urdf", tree / "pkg", tree / "share" / ROBOT_DATA_PACKAGE]
    assert allowed_mesh_roots(None) == []


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("near.stl", "pkg/urdf/near.stl"),  # relative, beside the URDF
        ("package://urdf/near.stl", "pkg/urdf/near.stl"),  # the folder named as the package
        ("file://{tree}/pkg/urdf/near.stl", "pkg/urdf/near.stl"),
        ("{tree}/pkg/urdf/near.stl", "pkg/urdf/near.stl"),
    ],
)
def test_names_that_resolve_under_a_root_are_read(tree, name, expected):
    folder = tree / "pkg" / "urdf"
    path, reason = resolve_mesh(name.format(tree=tree), [folder], [folder])
    assert (path, reason) == (tree / expected, "")


@pytest.mark.parametrize(
    "name",
    [
        "../meshes/arm.stl",
        "package://pkg/meshes/arm.stl",  # only from a folder above the URDF's
        "file://{tree}/elsewhere/other.stl",
        "{tree}/elsewhere/other.stl",
    ],
)
def test_names_that_resolve_outside_every_root_are_not_read(tree, name):
    folder = tree / "pkg" / "urdf"
    # Searching the parents too (as the loader used to) finds each file, outside the root.
    path, reason = resolve_mesh(name.format(tree=tree), [folder, tree, tree / "pkg"], [folder])
    assert path is None
    assert reason.endswith(f"is outside the allowed folders ({folder})")


def test_a_missing_file_and_an_unknown_scheme_are_not_read(tree):
    folder = tree / "pkg" / "urdf"
    assert resolve_mesh("nothing.stl", [folder], [folder]) == (
        None,
        f"no such file under the allowed folders ({folder})",
    )
    assert resolve_mesh("https://example.org/arm.stl", [folder], [folder]) == (
        None,
        "only package://, file:// and plain paths are read",
    )


def test_a_given_package_dir_makes_the_package_readable(tree):
    folder = tree / "pkg" / "urdf"
    path, _ = resolve_mesh("package://pkg/meshes/arm.stl", [tree, folder], [folder, tree])
    assert path == tree / "pkg" / "meshes" / "arm.stl"


def test_confined_urdf_names_the_checked_file_and_drops_the_others(tree):
    xml = (
        '<robot name="r"><link name="a"><visual><geometry><mesh filename="near.stl"/>'
        '</geometry></visual><collision><geometry><mesh filename="../meshes/arm.stl"/>'
        "</geometry></collision></link></robot>"
    )
    folder = tree / "pkg" / "urdf"
    confined, refused = confine_meshes(xml, [folder], [folder])
    assert f'filename="{folder / "near.stl"}"' in confined
    assert "arm.stl" not in confined and "<collision" not in confined
    assert [(m.link, m.kind, m.filename) for m in refused] == [
        ("a", "collision", "../meshes/arm.stl")
    ]
    assert refused[0].note().startswith("collision mesh '../meshes/arm.stl' of link 'a' not read")


def test_example_robot_data_robots_read_their_own_meshes():
    panda = load_robot("panda", strict_meshes=True)
    assert panda.refused_meshes == []
    assert panda.visual_model.ngeoms == 11


def test_strict_meshes_names_the_file_in_its_error(tree):
    urdf = tree / "pkg" / "urdf" / "arm.urdf"
    beam = '<cylinder radius="0.04" length="0.8"/>'
    xml = planar_arm_urdf([1.0, 0.8, 0.6], [5.0, 4.0, 3.0])
    assert xml.count(beam) == 1  # link2's beam
    urdf.write_text(xml.replace(beam, f'<mesh filename="{tree}/elsewhere/other.stl"/>'))
    with pytest.raises(RobotLoadError) as error:
        load_robot(urdf=urdf, strict_meshes=True)
    message = str(error.value)
    assert f"visual mesh '{tree}/elsewhere/other.stl' of link 'link2' not read: " in message
    assert message.endswith("(--strict-meshes)")
    robot = load_robot(urdf=urdf)
    assert [m.link for m in robot.refused_meshes] == ["link2"]
    # The beam is left out; the other five shapes of the arm are loaded.
    assert robot.visual_model.ngeoms == 5
