"""`dic import-model` on small sources written here: what it reads, what it assumes and says, and a refusal
naming the element for everything it cannot map."""

import subprocess
import sys

import pytest

from dicontrol.common.errors import ModelError
from dicontrol.importer.import_model import ImportOptions, import_model
from dicontrol.model.arm_file import read_arm_file
from dicontrol.model.mujoco_model import model_facts


def link(name, mass=1.0, z=0.25):
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="0.02" iyy="0.02" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>'
        f'<visual><geometry><mesh filename="package://nowhere/link.dae"/></geometry></visual></link>'
    )


def joint(name, parent, child, kind="revolute", effort="40", extra="", z=0.5):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {z}"/><axis xyz="0 1 0"/><limit effort="{effort}" lower="-2" upper="2" '
        f'velocity="2"/>{extra}</joint>'
    )


def urdf(tmp_path, *joints, links=("base", "l1", "l2", "tool")):
    """A planar 2-joint arm pointing up, a fixed tool link at its end, and whatever joints the test adds."""
    body = "".join(link(n) for n in links)
    fixed = (
        '<joint name="tool_fixed" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0 0 0.4"/></joint>'
    )
    text = f'<robot name="t">{body}{"".join(joints)}{fixed}</robot>'
    path = tmp_path / "t.urdf"
    path.write_text(text)
    return path


def two_joints(**kw):
    return (joint("j1", "base", "l1", z=0.1, **kw), joint("j2", "l1", "l2"))


def run(tmp_path, source, **kw):
    kw.setdefault("ee", "tool")
    kw.setdefault("task", ("x", "z"))
    kw.setdefault("q0", (0.3, -0.6))
    return import_model(ImportOptions(source=source, name="t", out=tmp_path / "out", **kw))


def test_a_small_urdf_imports_with_its_limits_and_the_assumptions_listed(tmp_path):
    """A small URDF imports with its limits and start posture, lists each assumed value, and agrees with Pinocchio."""
    result = run(tmp_path, urdf(tmp_path, *two_joints()))
    spec = read_arm_file(str(result.settings_path))
    assert spec.task == ("x", "z") and spec.q0 == (0.3, -0.6) and spec.ee_site == "ee"
    facts = model_facts(spec)
    assert facts.torque_limits == (40.0, 40.0) and facts.joint_limits == ((-2.0, 2.0), (-2.0, 2.0))
    assert spec.max_velocity == (2.0, 2.0)
    assert set(result.assumed) >= {"armature", "damping", "frictionloss", "actuator_lag_s", "stiffness"}
    assert "q0" not in result.assumed and "task" not in result.assumed  # given, not assumed
    assert any("dropped 4 visual and mesh collision elements" in n for n in result.notes)  # one a link
    assert result.agreement["gravity"] < 1e-12


@pytest.mark.parametrize(
    "joints, kw, message",
    [
        (two_joints(effort="0"), {}, r"joints \['j1'\] .* no torque limit .* --effort"),
        (
            (*two_joints(), joint("slide", "l2", "l3", kind="prismatic")),
            {},
            r"\['slide'\] .* not hinges .* --lock slide",
        ),
        ((*two_joints(), joint("m", "l2", "l3", extra='<mimic joint="j2"/>')), {}, "'m' mimics another .* --lock m"),
        (two_joints(), {"ee": "hand"}, "--ee 'hand' is neither a site nor a link .* links: .*tool"),
        (two_joints(), {"lock": ("j9",)}, "--lock j9: no such joint"),
        (two_joints(), {"task": None, "q0": None}, "the arm has 2 joints: give its task coordinates with --task"),
        (two_joints(), {"task": ("x", "y")}, r"the task \(.x., .y.\) is singular at q0"),  # it moves in x-z
    ],
)
def test_what_cannot_be_mapped_is_refused_naming_it(tmp_path, joints, kw, message):
    """Whatever the importer cannot map is refused with a message naming it and, where there is one, the flag to use."""
    links = ("base", "l1", "l2", "tool", "l3") if len(joints) > 2 else ("base", "l1", "l2", "tool")
    with pytest.raises(ModelError, match=message):
        run(tmp_path, urdf(tmp_path, *joints, links=links), **kw)


def test_a_missing_effort_is_assumed_when_given_and_listed(tmp_path):
    """A missing effort is taken from --effort for that joint only, and listed among the assumptions."""
    result = run(tmp_path, urdf(tmp_path, *two_joints(effort="0")), effort=25.0)
    assert model_facts(result.spec).torque_limits == (25.0, 40.0)
    assert result.assumed["torque_limit_nm"] == {"j1": 25.0}


def test_a_locked_slide_is_held_and_a_floating_base_refused(tmp_path):
    """A locked slide joint is held out of the arm's joints, and a floating base is refused."""
    source = urdf(
        tmp_path, *two_joints(), joint("slide", "l2", "l3", kind="prismatic"), links=("base", "l1", "l2", "tool", "l3")
    )
    spec = run(tmp_path, source, lock=("slide",)).spec
    assert spec.locked == ("slide",) and spec.joints == 2
    floating = urdf(
        tmp_path,
        '<joint name="free" type="floating"><parent link="base"/><child link="l1"/></joint>',
        joint("j2", "l1", "l2"),
    )
    with pytest.raises(ModelError, match="joint 'free' is floating: dic controls fixed-base arms"):
        run(tmp_path, floating)


MENAGERIE_STYLE = """<mujoco model="m">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="arm">
      <joint axis="0 1 0" range="-2 2" armature="0.05" damping="1" frictionloss="0.2"/>
      <position kp="500" forcerange="-30 30"/>
    </default>
  </default>
  <worldbody>
    <body name="l1" pos="0 0 0.1" childclass="arm">
      <joint name="j1"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.03" mass="1"/>
      <body name="l2" pos="0 0 0.5">
        <joint name="j2"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.03" mass="1"/>
        <site name="tip" pos="0 0 0.4"/>
      </body>
    </body>
  </worldbody>
  <include file="acts.xml"/>
</mujoco>"""


def test_an_mjcf_with_position_servos_set_by_classes_is_mapped_and_says_so(tmp_path):
    """An MJCF whose position servos are set by classes gets torque actuators with its limits, and the notes say so."""
    (tmp_path / "acts.xml").write_text(
        '<mujoco><actuator><position class="arm" joint="j1"/>'
        '<position class="arm" joint="j2" forcerange="-12 12"/></actuator></mujoco>'
    )
    source = tmp_path / "m.xml"
    source.write_text(MENAGERIE_STYLE)
    result = run(tmp_path, source, ee="tip")
    facts = model_facts(result.spec)
    assert facts.torque_limits == (30.0, 12.0) and facts.joint_limits == ((-2.0, 2.0), (-2.0, 2.0))
    assert any("replaced the position servos of j1, j2" in n for n in result.notes)
    # the source's own joint dynamics are read, not assumed; the geoms' inertia is kept (written explicitly)
    assert "armature" not in result.assumed and "damping" not in result.assumed
    assert result.agreement["mass_matrix"] < 1e-12


def test_the_command_line_writes_both_files_and_prints_what_it_did(tmp_path):
    """The command line writes both files and says what it assumed; a missing source fails saying so, no traceback."""
    source = urdf(tmp_path, *two_joints())
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "import-model",
            str(source),
            "--ee",
            "tool",
            "--name",
            "two",
            "--out",
            str(tmp_path / "arms"),
            "--task",
            "x,z",
            "--q0",
            "0.3,-0.6",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "arms" / "two.xml").is_file() and (tmp_path / "arms" / "two.yaml").is_file()
    assert "assumed armature" in res.stdout and "MuJoCo against Pinocchio" in res.stdout
    shown = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "robots", "--json", str(tmp_path / "arms" / "two.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert '"name": "two"' in shown.stdout and '"task": [\n        "x",' in shown.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "import-model",
            str(tmp_path / "none.urdf"),
            "--ee",
            "tool",
            "--name",
            "x",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode != 0 and "no file" in bad.stderr and "Traceback" not in bad.stderr


def test_a_urdfs_joint_dynamics_are_read_and_only_the_missing_assumed(tmp_path):
    """A URDF's own damping and friction are kept, and only the joints lacking them get assumed values."""
    source = urdf(
        tmp_path,
        joint("j1", "base", "l1", z=0.1),
        joint("j2", "l1", "l2", extra='<dynamics damping="0.7" friction="0.2"/>'),
    )
    result = run(tmp_path, source)
    from dicontrol.model.mujoco_model import load_mujoco_model

    m = load_mujoco_model(result.spec)
    assert m.dof_damping[1] == 0.7 and m.dof_frictionloss[1] == 0.2
    assert list(result.assumed["damping"]) == ["j1"] and list(result.assumed["frictionloss"]) == ["j1"]
    assert m.dof_damping[0] == result.assumed["damping"]["j1"] == round(0.5 / 87 * 40, 6)


def test_keep_locks_every_other_joint(tmp_path):
    """--keep locks every joint it does not name; an unknown joint, or --keep with --lock, is refused."""
    source = urdf(
        tmp_path, *two_joints(), joint("slide", "l2", "l3", kind="prismatic"), links=("base", "l1", "l2", "tool", "l3")
    )
    assert run(tmp_path, source, keep=("j1", "j2")).spec.locked == ("slide",)
    with pytest.raises(ModelError, match="--keep j7: no such joint"):
        run(tmp_path, source, keep=("j1", "j7"))
    with pytest.raises(ModelError, match="not both"):
        run(tmp_path, source, keep=("j1", "j2"), lock=("slide",))


def test_an_mjcf_with_an_unnamed_joint_is_refused_naming_it(tmp_path):
    """An MJCF with an unnamed joint is refused naming the joint's index."""
    source = tmp_path / "m.xml"
    source.write_text(
        MENAGERIE_STYLE.replace('<joint name="j2"/>', "<joint/>").replace('<include file="acts.xml"/>', "")
    )
    with pytest.raises(ModelError, match=r"every joint needs a name of its own .* joints \[1\] have none"):
        run(tmp_path, source, ee="tip")
