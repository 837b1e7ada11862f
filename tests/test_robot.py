"""Loading robots: the built-in arm, URDF files and strings, example-robot-data; bad input."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_close

from redundancy.exceptions import FrameNotFound, InvalidInput, RobotLoadError, UnknownRobot
from redundancy.model.planar_arm import planar_arm_urdf
from redundancy.model.robot import available_robots, load_robot

# --- small URDFs built in the tests ------------------------------------------------------

GOOD_INERTIA = "ixx='0.1' iyy='0.1' izz='0.1' ixy='0' ixz='0' iyz='0'"


def link(name: str, mass: float = 1.0, inertia: str = GOOD_INERTIA) -> str:
    return (
        f"<link name='{name}'><inertial><origin xyz='0.5 0 0'/><mass value='{mass}'/>"
        f"<inertia {inertia}/></inertial></link>"
    )


def joint(name: str, parent: str, child: str, kind: str = "revolute", axis: str = "0 0 1") -> str:
    limit = (
        "<limit lower='-3' upper='3' effort='10' velocity='1'/>"
        if kind in ("revolute", "prismatic")
        else ""
    )
    return (
        f"<joint name='{name}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>"
        f"<origin xyz='1 0 0'/><axis xyz='{axis}'/>{limit}</joint>"
    )


def urdf(*parts: str) -> str:
    return "<robot name='test'>" + "".join(parts) + "</robot>"


def two_link(b_mass: float = 1.0, b_inertia: str = GOOD_INERTIA, kind: str = "revolute") -> str:
    """world -j1-> a -j2-> b."""
    return urdf(
        "<link name='world'/>",
        link("a"),
        link("b", b_mass, b_inertia),
        joint("j1", "world", "a", kind),
        joint("j2", "a", "b", kind, axis="0 0 1" if kind == "revolute" else "0 1 0"),
    )


# --- loading -----------------------------------------------------------------------------


def test_default_is_the_built_in_paper_arm(paper_arm):
    robot = paper_arm
    assert robot.name == "planar_rrr"
    assert robot.nv == 3
    assert robot.joint_names == ["joint1", "joint2", "joint3"]
    assert robot.frame == "ee"
    assert robot.task == "planar"
    assert robot.task_dim == 2
    assert robot.is_planar
    assert_close(robot.planar_axis, [0.0, 0.0, 1.0])
    assert_close(robot.q_home, np.zeros(3))
    masses = [robot.model.inertias[j].mass for j in range(1, 4)]
    assert_close(masses, [10.0, 10.0, 10.0])
    for j in range(1, 4):
        assert_close(robot.model.inertias[j].lever, [0.5, 0.0, 0.0])
        assert_close(robot.model.inertias[j].inertia[2, 2], 10.0 / 12.0)
    assert_close(robot.joint_positions([0.0, 0.0, 0.0])[-1], [3.0, 0.0, 0.0])
    assert "planar_rrr" in robot.describe()


def test_built_in_by_name_and_from_another_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    robot = load_robot("planar_rrr")
    assert robot.nv == 3 and robot.frame == "ee"


def test_available_robots_lists_built_in_first():
    names = available_robots()
    assert names[0] == "planar_rrr"
    assert {"panda", "ur5"} <= set(names)


def test_from_a_file_path_in_another_working_directory(tmp_path, monkeypatch):
    folder = tmp_path / "arms"
    folder.mkdir()
    path = folder / "long_arm.urdf"
    path.write_text(planar_arm_urdf([0.5, 1.5, 1.0, 0.25], [1, 2, 3, 4]))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    for source in (path, str(path), "../arms/long_arm.urdf"):
        robot = load_robot(urdf=source)
        assert robot.name == "long_arm"
        assert robot.nv == 4
        assert robot.frame == "ee"
        assert_close(robot.joint_positions(np.zeros(4))[-1], [3.25, 0.0, 0.0])
        assert str(folder) in robot.package_dirs


def test_from_a_urdf_string_infers_the_frame():
    robot = load_robot(urdf=planar_arm_urdf([1.0, 0.5], [2.0, 1.0]))
    assert robot.nv == 2 and robot.frame == "ee" and robot.task == "planar"
    assert any("inferred as 'ee'" in note for note in robot.notes)


def test_continuous_joints_become_unbounded():
    text = urdf(
        "<link name='world'/>",
        link("a"),
        link("b"),
        joint("j1", "world", "a", "continuous"),
        joint("j2", "a", "b"),
    )
    robot = load_robot(urdf=text, frame="b")
    assert robot.continuous_joints == ["j1"]
    assert robot.model.nq == robot.model.nv == 2
    assert robot.model.lowerPositionLimit[0] == -np.inf
    assert robot.model.upperPositionLimit[0] == np.inf


def test_panda_fingers_locked():
    robot = load_robot("panda")
    assert robot.nv == 7
    assert robot.frame == "panda_hand_tcp"
    assert robot.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert not robot.is_planar
    assert robot.task == "position" and robot.task_dim == 3
    assert any("panda_finger_joint1" in note for note in robot.notes)
    assert robot.terms(robot.q_home).J.shape == (3, 7)


def test_ur5():
    robot = load_robot("ur5")
    assert robot.nv == 6
    assert robot.frame == "tool0"
    assert not robot.is_planar
    assert robot.task_dim == 3


@pytest.mark.parametrize(
    ("name", "task", "rows"),
    [
        ("planar_rrr", "planar", [0, 1]),
        ("panda", "position", [0, 1, 2]),
        ("panda", "pose", [0, 1, 2, 3, 4, 5]),
    ],
)
def test_task_dimensions(name, task, rows):
    robot = load_robot(name, task=task)
    assert robot.task == task
    assert robot.task_rows.tolist() == rows
    assert robot.task_dim == len(rows)
    t = robot.terms(robot.q_home)
    assert t.J.shape == (len(rows), robot.nv)
    assert t.x.shape == (len(rows),)


def test_vertical_planar_task_is_x_z(make_arm):
    robot = make_arm([1, 1, 1, 1], [1, 1, 1, 1], plane="xz")
    assert_close(robot.planar_axis, [0.0, 1.0, 0.0])
    assert robot.task_rows.tolist() == [0, 2]


def test_gravity_on_and_off(make_arm):
    on = make_arm([1, 1, 1], [1, 1, 1], plane="xz")
    off = make_arm([1, 1, 1], [1, 1, 1], plane="xz", gravity=False)
    assert_close(on.model.gravity.linear, [0.0, 0.0, -9.81])
    assert_close(off.model.gravity.linear, np.zeros(3))
    q = [0.3, 0.2, 0.1]
    assert np.abs(on.terms(q).g).min() > 1.0
    assert_close(off.terms(q).g, np.zeros(3))
    assert_close(off.terms(q, [1.0, -1.0, 2.0]).b, on.terms(q, [1.0, -1.0, 2.0]).c)


# --- bad input ---------------------------------------------------------------------------


def test_missing_file(tmp_path):
    missing = tmp_path / "no_such.urdf"
    with pytest.raises(RobotLoadError, match=r"URDF file not found: .*no_such\.urdf"):
        load_robot(urdf=missing)


def test_malformed_xml():
    with pytest.raises(RobotLoadError, match=r"malformed XML: mismatched tag: line 1"):
        load_robot(urdf="<robot name='x'><link name='a'></robot>")


def test_malformed_xml_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'>\n<link name='a'>\n</robot>\n")
    with pytest.raises(RobotLoadError, match=r"broken\.urdf: malformed XML: .*line 3"):
        load_robot(urdf=path)


def test_not_a_urdf():
    with pytest.raises(RobotLoadError, match=r"the root element is <sdf>, a URDF needs <robot>"):
        load_robot(urdf="<sdf version='1.6'/>")


def test_unknown_frame_lists_the_frames():
    with pytest.raises(
        FrameNotFound, match=r"frame 'tip' not found .*frames that exist: .*link3, .*ee"
    ):
        load_robot(frame="tip")
    try:
        load_robot(frame="tip")
    except FrameNotFound as err:
        assert err.frame == "tip"
        assert {"ee", "link1", "link2", "link3"} <= set(err.available)


def test_unknown_robot_name():
    with pytest.raises(
        UnknownRobot, match=r"unknown robot 'no_such_arm'; built-in: planar_rrr, planar_4r; .*panda"
    ):
        load_robot("no_such_arm")


def test_robot_and_urdf_together():
    with pytest.raises(InvalidInput, match=r"either a robot name or a URDF, not both"):
        load_robot("planar_rrr", urdf=planar_arm_urdf([1, 1], [1, 1]))


def test_unknown_task():
    with pytest.raises(InvalidInput, match=r"unknown task 'orientation'; expected one of planar"):
        load_robot(task="orientation")


def test_task_larger_than_the_joints():
    with pytest.raises(InvalidInput, match=r"task 'pose' has dimension 6, more than the 3 joints"):
        load_robot(task="pose")


def test_planar_task_on_a_spatial_arm():
    with pytest.raises(InvalidInput, match=r"task 'planar' needs a planar chain"):
        load_robot("panda", task="planar")


@pytest.mark.parametrize(
    ("q", "qd", "message"),
    [
        (
            [0.1, 0.2],
            None,
            r"q must have 3 entries, one per joint \(joint1, joint2, joint3\); got shape \(2,\)",
        ),
        ([0.1, 0.2, 0.3], [0.0, 0.0], r"qd must have 3 entries, one per joint .*got shape \(2,\)"),
        ([0.1, 0.2, 0.3, 0.4], None, r"q must have 3 entries.*got shape \(4,\)"),
        ([0.1, np.nan, 0.3], None, r"q must be finite; entry 1 \(joint2\) is nan"),
        ([0.1, 0.2, np.inf], None, r"q must be finite; entry 2 \(joint3\) is inf"),
        ([0.1, 0.2, 0.3], [np.nan, 0.0, 0.0], r"qd must be finite; entry 0 \(joint1\) is nan"),
        ([0.1, 0.2, 0.3], [0.0, -np.inf, 0.0], r"qd must be finite; entry 1 \(joint2\) is -inf"),
        ("abc", None, r"q must be a vector of numbers; got 'abc'"),
    ],
)
def test_bad_states(paper_arm, q, qd, message):
    with pytest.raises(InvalidInput, match=message):
        paper_arm.check_state(q, qd)
    with pytest.raises(InvalidInput, match=message):
        paper_arm.terms(q, qd)


def test_floating_joint():
    text = urdf(
        "<link name='world'/>",
        link("a"),
        link("b"),
        joint("free", "world", "a", "floating"),
        joint("j", "a", "b"),
    )
    with pytest.raises(
        RobotLoadError, match=r"joint 'free' is floating: a floating or mobile base"
    ):
        load_robot(urdf=text)


def test_closed_loop():
    text = urdf(
        "<link name='world'/>",
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "world", "a"),
        joint("j2", "a", "b"),
        joint("j3", "a", "c"),
        joint("j4", "c", "b"),
    )
    with pytest.raises(
        RobotLoadError,
        match=r"link 'b' is the child of both 'j2' and 'j4': a closed kinematic loop",
    ):
        load_robot(urdf=text)


def test_tree_with_two_end_effectors_and_no_frame():
    text = urdf(
        "<link name='world'/>",
        link("a"),
        link("left"),
        link("right"),
        joint("j1", "world", "a"),
        joint("j2", "a", "left"),
        joint("j3", "a", "right"),
    )
    with pytest.raises(
        RobotLoadError,
        match=r"a tree with several end-effectors \(left, right\); choose one with frame",
    ):
        load_robot(urdf=text)
    robot = load_robot(urdf=text, frame="left")
    assert robot.joint_names == ["j1", "j2"]
    assert any("j3" in note for note in robot.notes)


def test_prismatic_only_chain():
    with pytest.raises(RobotLoadError, match=r"the chain has no revolute joint"):
        load_robot(urdf=two_link(kind="prismatic"), frame="b")


def test_zero_mass_link():
    with pytest.raises(RobotLoadError, match=r"link 'b' \(moved by joint 'j2'\) has mass 0.0 kg"):
        load_robot(urdf=two_link(b_mass=0.0))


def test_link_without_inertial():
    text = urdf(
        "<link name='world'/>",
        link("a"),
        "<link name='b'/>",
        joint("j1", "world", "a"),
        joint("j2", "a", "b"),
    )
    with pytest.raises(RobotLoadError, match=r"link 'b' .*has mass 0.0 kg"):
        load_robot(urdf=text)


@pytest.mark.parametrize(
    "inertia",
    [
        "ixx='0.1' iyy='0.1' izz='-0.1' ixy='0' ixz='0' iyz='0'",
        "ixx='0.1' iyy='0.1' izz='0' ixy='0' ixz='0' iyz='0'",
        "ixx='0.1' iyy='0.1' izz='0.1' ixy='0.2' ixz='0' iyz='0'",
    ],
    ids=["negative", "zero", "off-diagonal"],
)
def test_non_positive_definite_inertia(inertia):
    with pytest.raises(
        RobotLoadError, match=r"link 'b' has a rotational inertia that is not positive definite"
    ):
        load_robot(urdf=two_link(b_inertia=inertia))


def test_a_joint_naming_a_missing_link():
    text = urdf("<link name='world'/>", link("a"), joint("j1", "world", "ghost"))
    with pytest.raises(
        RobotLoadError, match=r"joint 'j1' names link 'ghost', which does not exist"
    ):
        load_robot(urdf=text)


def test_path_in_error_for_missing_file_mentions_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RobotLoadError, match=re.escape(f"working directory {Path.cwd()}")):
        load_robot(urdf="arm.urdf")


def test_spatial_task_on_a_planar_chain_is_refused():
    with pytest.raises(InvalidInput, match="task 'position' on a planar chain.*use task 'planar'"):
        load_robot(task="position")


def test_meshes_of_a_urdf_file_resolve_only_from_the_folders_given():
    from example_robot_data.robots_loader import PandaLoader

    loader = PandaLoader()
    # Its meshes are two folders above the URDF's: not read unless that is given.
    alone = load_robot(urdf=loader.df_path, frame="panda_hand_tcp")
    assert alone.visual_model.ngeoms == 0
    assert any("visual mesh 'package://example-robot-data/" in note for note in alone.notes)
    share = str(Path(loader.model_path).parent.parent)
    robot = load_robot(urdf=loader.df_path, frame="panda_hand_tcp", package_dirs=[share])
    assert robot.visual_model.ngeoms > 0
    assert not any("geometry not loaded" in note or "not read" in note for note in robot.notes)


# --- URDF features the loader must not get wrong ---------------------------------------


def mimic_arm(branch: bool) -> str:
    """world -j1-> a -j2-> b; on the chain b -j3-> c with j3 mimicking j2, or a branch
    a -j3-> c -j4-> d with j4 mimicking j3 (a gripper's fingers)."""

    def mimicking(text: str, of: str) -> str:
        return text.replace("</joint>", f"<mimic joint='{of}' multiplier='2' offset='0'/></joint>")

    parts = ["<link name='world'/>", link("a"), link("b"), link("c")]
    parts += [joint("j1", "world", "a"), joint("j2", "a", "b")]
    if branch:
        parts += [link("d"), joint("j3", "a", "c"), mimicking(joint("j4", "c", "d"), "j3")]
    else:
        parts += [mimicking(joint("j3", "b", "c"), "j2")]
    return urdf(*parts)


def test_a_mimic_joint_on_the_chain_is_refused_not_taken_as_independent():
    message = (
        "URDF string: joint 'j3' mimics joint 'j2' (<mimic>) on the chain to the end-effector; "
        "coupled joints are not supported (treating it as an independent joint would add a "
        "degree of freedom the arm does not have); remove the <mimic> to study it as "
        "independent, or make the joint fixed"
    )
    with pytest.raises(RobotLoadError, match=re.escape(message)):
        load_robot(urdf=mimic_arm(branch=False), frame="c")


def test_a_mimic_without_the_joint_it_mimics_is_refused():
    text = mimic_arm(branch=True).replace("<mimic joint='j3'", "<mimic", 1)
    message = (
        "URDF string: joint 'j4' has a <mimic> without the joint it mimics; "
        'give <mimic joint="NAME">'
    )
    with pytest.raises(RobotLoadError, match=f"^{re.escape(message)}$"):
        load_robot(urdf=text, frame="b")


def test_a_mimic_joint_off_the_chain_is_locked():
    robot = load_robot(urdf=mimic_arm(branch=True), frame="b")
    assert robot.joint_names == ["j1", "j2"]
    assert "locked joints not on the chain to 'b': j3, j4" in robot.notes


def test_a_zero_joint_axis_is_refused():
    text = two_link().replace("<axis xyz='0 0 1'/>", "<axis xyz='0 0 0'/>", 1)
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            "URDF string: joint 'j1' has a zero axis (<axis xyz=\"0 0 0\">); a revolute or "
            'prismatic joint needs a non-zero axis, e.g. xyz="0 0 1"'
        ),
    ):
        load_robot(urdf=text)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "<mass value='1.0'/>",
            "<mass value='nan'/>",
            "link 'b': <mass value=\"nan\"> is NaN; give finite numbers [kg]",
        ),
        (
            "izz='0.1'",
            "izz='NaN'",
            "link 'b': <inertia izz=\"NaN\"> is NaN; give finite numbers [kg m^2]",
        ),
        (
            "<origin xyz='1 0 0'/><axis xyz='0 0 1'/><limit lower='-3' upper='3' "
            "effort='10' velocity='1'/></joint></robot>",
            "<origin xyz='1 nan 0'/><axis xyz='0 0 1'/><limit lower='-3' upper='3' "
            "effort='10' velocity='1'/></joint></robot>",
            "joint 'j2': <origin xyz=\"1 nan 0\"> is NaN; give finite numbers [m, rad]",
        ),
        (
            "<mass value='1.0'/>",
            "<mass value='inf'/>",
            "link 'b': <mass value=\"inf\"> is infinite; give finite numbers [kg]",
        ),
        (
            "<mass value='1.0'/>",
            "<mass value='heavy'/>",
            "link 'b': <mass value=\"heavy\"> is not a number; give finite numbers [kg]",
        ),
    ],
    ids=["mass", "inertia", "origin", "infinite", "not-a-number"],
)
def test_nan_in_a_mass_inertia_or_origin_is_reported_as_nan(old, new, message):
    text = two_link()
    # the last occurrence: link b's inertial, or joint j2's origin
    head, _, tail = text.rpartition(old)
    assert head, old
    with pytest.raises(RobotLoadError, match=re.escape(f"URDF string: {message}")):
        load_robot(urdf=head + new + tail)


def test_an_inertia_breaking_the_triangle_inequality_is_refused():
    inertia = "ixx='1' iyy='1' izz='5' ixy='0' ixz='0' iyz='0'"
    message = (
        "URDF string: link 'b' has principal moments of inertia [1.0, 1.0, 5.0] kg m^2 that "
        "break the triangle inequality: the largest, 5, exceeds the sum of the other two, 2; "
        "no rigid body has them (check the <inertia> values)"
    )
    with pytest.raises(RobotLoadError, match=re.escape(message)):
        load_robot(urdf=two_link(b_inertia=inertia))
    # A thin rod is at the bound (1 + 1 = 2), and loads.
    load_robot(urdf=two_link(b_inertia="ixx='1' iyy='1' izz='2' ixy='0' ixz='0' iyz='0'"))


def long_chain(links: int, fixed: int = 0, axis_of=lambda i: "0 0 1") -> str:
    """A chain of ``links`` revolute links, then ``fixed`` dummy links fixed one after another."""
    parts = ["<link name='world'/>"]
    parent = "world"
    for i in range(links):
        parts += [link(f"l{i}"), joint(f"j{i}", parent, f"l{i}", axis=axis_of(i))]
        parent = f"l{i}"
    for k in range(fixed):
        parts += [f"<link name='d{k}'/>", joint(f"f{k}", parent, f"d{k}", "fixed")]
        parent = f"d{k}"
    return urdf(*parts)


def test_a_2000_link_chain_is_refused_clearly():
    with pytest.raises(
        RobotLoadError,
        match=re.escape(
            "URDF string: the URDF has 2000 movable joints; the toolkit handles at most 200 "
            "(serial arms have a few dozen)"
        ),
    ):
        load_robot(urdf=long_chain(2000))


def test_a_chain_deeper_than_the_parser_can_recurse_is_refused_clearly():
    # Pinocchio's parser crashes (a segmentation fault) on a chain about 4,000 links deep.
    with pytest.raises(
        RobotLoadError,
        match=re.escape("URDF string: the URDF is 4004 links deep (from the root 'world')"),
    ):
        load_robot(urdf=long_chain(3, fixed=4000))
    robot = load_robot(urdf=long_chain(3, fixed=2000))  # 2,000 fixed links in a row load
    assert robot.frame == "d1999" and robot.nv == 3


def test_ten_thousand_fixed_dummy_links_load_and_the_frame_is_the_chains_tip():
    """Frame inference is one pass over the frames (it was quadratic: minutes for 60,000)."""
    arm = long_chain(4, axis_of=lambda i: "0 0 1" if i % 2 == 0 else "0 1 0")
    arm = arm.replace(
        "</robot>", "<link name='tool0'/>" + joint("tool", "l3", "tool0", "fixed") + "</robot>"
    )
    # 10,000 sensor-like frames hanging off the base and the inner links.
    dummies = "".join(
        f"<link name='s{k}'/>"
        + joint(f"s{k}_joint", ["world", "l0", "l1", "l2"][k % 4], f"s{k}", "fixed")
        for k in range(10_000)
    )
    robot = load_robot(urdf=arm.replace("</robot>", dummies + "</robot>"))
    assert robot.frame == "tool0" and robot.nv == 4
    assert "end-effector frame inferred as 'tool0' (the last frame of the chain)" in robot.notes
    assert "10000 empty fixed leaf links off the arm's end left out (frames only)" in robot.notes[0]
    # Leaving them out changes nothing the study uses: the arm without them is the same.
    plain = load_robot(urdf=arm)
    q = np.array([0.3, -0.5, 0.7, 0.2])
    assert_close(robot.terms(q).H, plain.terms(q).H, tol=1e-14, what="H")
    assert_close(robot.terms(q).x, plain.terms(q).x, tol=1e-14, what="x")
    # A dummy asked for by name is kept.
    assert load_robot(urdf=arm.replace("</robot>", dummies + "</robot>"), frame="s7").frame == "s7"


def test_a_link_and_a_joint_of_the_same_name_do_not_stop_the_loader():
    """Unitree z1 names a link and a fixed joint 'gripperStator'; Pinocchio's
    getFrameId refused to choose (ValueError: Several frames match the filter)."""
    text = two_link().replace(
        "</robot>", "<link name='tip'/>" + joint("tip", "b", "tip", "fixed") + "</robot>"
    )
    robot = load_robot(urdf=text, frame="tip")
    assert robot.model.frames[robot.frame_id].name == "tip"
    assert str(robot.model.frames[robot.frame_id].type) == "BODY"


def test_a_complex_configuration_is_refused_not_cut_to_its_real_part():
    robot = load_robot()
    with pytest.raises(InvalidInput, match=re.escape("q must be real; got the complex vector")):
        robot.joint_positions(np.array([1 + 1j, 0.0, 0.0]))
    with pytest.raises(InvalidInput, match=re.escape("q must be real; got the complex vector")):
        robot.joint_positions([0.5, 2j, 0.0])
