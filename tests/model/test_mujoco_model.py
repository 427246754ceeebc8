"""The one model reader: limits from the compiled model (defaults and includes count), and a clear refusal
for every model the plant cannot drive as torques."""

import dataclasses

import pytest

from dicontrol.common.errors import ModelError
from dicontrol.model.mujoco_model import model_facts, model_files
from dicontrol.model.robots import get_robot

LAGGED = 'dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0"'


def arm(
    tmp_path,
    actuators,
    *,
    joints=('<joint name="j1"/>', '<joint name="j2"/>'),
    defaults="",
    site=True,
    name="arm.xml",
    extra="",
):
    """A two-link arm in the x-z plane whose joints, actuators and defaults the test writes."""
    j1, j2 = joints
    text = f"""<mujoco model="t">
  <compiler angle="radian" autolimits="true"/>
  {extra}
  <default>
    <joint type="hinge" axis="0 1 0"/>
    {defaults}
  </default>
  <worldbody>
    <body name="l1" pos="0 0 1">
      {j1}
      <inertial pos="0.25 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="l2" pos="0.5 0 0">
        {j2}
        <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        {'<site name="ee" pos="0.4 0 0"/>' if site else ""}
      </body>
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
</mujoco>"""
    path = tmp_path / name
    path.write_text(text)
    return dataclasses.replace(get_robot("planar2r"), model_path=path)


GOOD = f'<general joint="j1" {LAGGED} forcerange="-80 80"/><general joint="j2" {LAGGED} forcerange="-50 50"/>'


def test_limits_set_through_default_classes_are_read(tmp_path):
    """A joint range and an actuator's limits given by a <default> class (Menagerie's pattern), invisible
    to a reader of the raw XML, come from the compiled model."""
    spec = arm(
        tmp_path,
        f'<general class="big" joint="j1" {LAGGED}/><general joint="j2" {LAGGED} ctrlrange="-30 30"/>',
        joints=('<joint name="j1" class="big"/>', '<joint name="j2" range="-2 2"/>'),
        defaults='<default class="big"><joint range="-1.5 1.5"/><general forcerange="-80 80"/></default>',
    )
    facts = model_facts(spec)
    assert facts.joint_names == ("j1", "j2")
    assert facts.joint_limits == ((-1.5, 1.5), (-2.0, 2.0))
    # robosuite's pattern: the limit in ctrlrange only (gain 1: the largest torque asked for)
    assert facts.torque_limits == (80.0, 30.0)
    assert facts.actuator_lag_s == (0.002, 0.002)


def test_the_tightest_of_forcerange_ctrlrange_and_actuatorfrcrange_is_the_limit(tmp_path):
    """A joint's torque limit is the tightest of its actuator's forcerange and ctrlrange and its actuatorfrcrange."""
    spec = arm(
        tmp_path,
        f'<general joint="j1" {LAGGED} forcerange="-80 80" ctrlrange="-60 60"/>'
        f'<general joint="j2" {LAGGED} forcerange="-50 50"/>',
        joints=('<joint name="j1"/>', '<joint name="j2" actuatorfrcrange="-40 40"/>'),
    )
    assert model_facts(spec).torque_limits == (60.0, 40.0)


def test_an_included_file_is_read_and_hashed(tmp_path):
    """An included file's actuators count in the limits, and the file is among those the model is hashed from."""
    (tmp_path / "acts.xml").write_text(f"<mujoco><actuator>{GOOD}</actuator></mujoco>")
    spec = arm(tmp_path, "", extra='<include file="acts.xml"/>')
    # the include sits inside <mujoco> before <default>: MuJoCo merges its <actuator> section
    assert model_facts(spec).torque_limits == (80.0, 50.0)
    assert [p.name for p in model_files(spec.model_path)] == ["arm.xml", "acts.xml"]


@pytest.mark.parametrize(
    "actuators, joints, site, rule",
    [
        (
            f'<position joint="j1" kp="100" forcerange="-80 80"/><general joint="j2" {LAGGED} forcerange="-5 5"/>',
            None,
            True,
            "biastype affine .* position servo",
        ),
        (
            '<general joint="j1" dyntype="filter" dynprm="0.002" gainprm="100" biastype="affine" biasprm="0 -100 -10" '
            'forcerange="-8 8"/>'
            f'<general joint="j2" {LAGGED} forcerange="-5 5"/>',
            None,
            True,
            "biastype affine",
        ),
        (
            '<motor joint="j1" forcerange="-8 8"/><motor joint="j2" forcerange="-5 5"/>',
            None,
            True,
            "no first-order lag",
        ),
        (
            f'<general joint="j1" {LAGGED}/><general joint="j2" {LAGGED} forcerange="-5 5"/>',
            None,
            True,
            "'j1' has no torque limit above zero",
        ),
        (
            f'<general joint="j1" {LAGGED} forcerange="0 8"/><general joint="j2" {LAGGED} forcerange="-5 5"/>',
            None,
            True,
            "'j1' has no torque limit above zero",
        ),
        (
            f'<general joint="j2" {LAGGED} forcerange="-5 5"/><general joint="j1" {LAGGED} forcerange="-8 8"/>',
            None,
            True,
            "actuator 0 .* drives 'j2', not joint 0 \\('j1'\\)",
        ),
        (f'<general joint="j1" {LAGGED} forcerange="-8 8"/>', None, True, "1 actuators for 2 joints"),
        (
            f'<general joint="j1" {LAGGED} forcerange="-8 8" gear="2"/><general joint="j2" {LAGGED} '
            f'forcerange="-5 5"/>',
            None,
            True,
            "gear 2",
        ),
        (GOOD, None, False, "no end-effector site 'ee'"),
        (GOOD, ('<joint name="j1"/>', '<joint name="j2" type="slide" axis="1 0 0"/>'), True, "'j2' is a slide joint"),
    ],
)
def test_a_model_the_plant_cannot_drive_is_refused_naming_the_rule(tmp_path, actuators, joints, site, rule):
    """A model the plant cannot drive as torques is refused with a message naming the rule it breaks."""
    spec = arm(tmp_path, actuators, joints=joints or ('<joint name="j1"/>', '<joint name="j2"/>'), site=site)
    with pytest.raises(ModelError, match=rule):
        model_facts(spec)


def test_the_plant_refuses_it_too(tmp_path, monkeypatch):
    """The plant's simulation checks the same rules (it reads through the same function)."""
    from orchestrator.resolve import resolve_config
    from plant import simulation

    spec = arm(tmp_path, '<motor joint="j1" forcerange="-8 8"/><motor joint="j2" forcerange="-5 5"/>')
    monkeypatch.setattr(simulation, "get_robot", lambda name: spec)  # the plant's lookup, at the bad model
    with pytest.raises(ModelError, match="no first-order lag"):
        simulation.ArmSimulation(resolve_config("planar2r"))


def test_the_catalogue_arms_pass_every_rule():
    """Every catalogue arm, and a chain, passes every rule with a torque limit above zero for each joint."""
    from dicontrol.model.robots import ROBOTS

    for name in [*ROBOTS, "chain5"]:
        facts = model_facts(get_robot(name))
        assert len(facts.torque_limits) == get_robot(name).joints and min(facts.torque_limits) > 0


def test_an_integrators_ctrlrange_is_no_torque_limit_its_actrange_is(tmp_path):
    """dyntype integrator: ctrl is the activation's rate, so only actrange bounds the torque (the plant also
    refuses such an actuator: no first-order lag)."""
    from dicontrol.importer.source import _mjcf_limits
    from dicontrol.model.mujoco_model import load_mujoco_model

    spec = arm(
        tmp_path,
        '<general joint="j1" dyntype="integrator" gainprm="30" ctrlrange="-1 1"/>'
        '<general joint="j2" dyntype="integrator" gainprm="30" ctrlrange="-1 1" actlimited="true" '
        'actrange="-0.5 0.5"/>',
    )
    limits, _ = _mjcf_limits(load_mujoco_model(spec))
    assert limits == {"j2": 15.0}


def test_the_facts_follow_an_edited_file(tmp_path):
    """After the model file is edited its facts are read again, not served from a stale cache."""
    import os

    spec = arm(tmp_path, GOOD)
    assert model_facts(spec).torque_limits == (80.0, 50.0)
    spec.model_path.write_text(spec.model_path.read_text().replace('forcerange="-80 80"', 'forcerange="-8 8"'))
    os.utime(spec.model_path, ns=(1, 10**18))  # a distinct modification time, whatever the clock's resolution
    assert model_facts(spec).torque_limits == (8.0, 50.0)
