"""The fuzzing campaign on the in-memory bus with the real parts: every forged message refused and counted.

Fast and exact (no transport in between); the same campaign on real processes over Zenoh is
tests/integration/test_fuzz.py.
"""

from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from dicontrol.bus.interface import Message, received
from dicontrol.bus.memory_bus import MemoryNetwork
from dicontrol.fuzz.forge import DRIVE_PART_KINDS, FLAWS, PART_KINDS, Forger, expected_refusals
from dicontrol.protocol.wire import MAX_STEP, decode_map
from joint_agent.agent_part import AgentPart
from orchestrator.orchestrator_part import Orchestrator
from orchestrator.resolve import resolve_config
from plant.plant_part import PlantPart


class _Arm:
    """planar3r on one MemoryNetwork, stepped as real time steps it (sense, compute, integrate)."""

    def __init__(self, robot="planar3r", **changes):
        self.cfg = replace(resolve_config(robot), **changes)
        self.net = MemoryNetwork()
        self.orchestrator = Orchestrator(self.net.bus("orchestrator"), self.cfg)
        self.plant = PlantPart(self.net.bus("plant"), self.cfg)
        self.agents = [AgentPart(self.net.bus(f"agent{i}"), self.cfg, i) for i in range(len(self.cfg.q0))]
        for a in self.agents:
            a.announce()
            a.fetch_rows()
        self.net.pump()
        self.client = self.net.bus("fuzzer")

    def run(self, steps):
        for _ in range(steps):
            self.plant.publish_sensing()
            self.net.pump()
            for a in self.agents:
                a.step_realtime()
            self.net.pump()
            self.plant.integrate()

    def refusals(self):
        parts = {"plant": self.plant, "orchestrator": self.orchestrator, **{a.name: a for a in self.agents}}
        return Counter({(name, key): n for name, p in parts.items() for key, n in p.rejections.counts.items()})


def _send(arm, messages):
    for m in messages:
        if m.kind == "set":
            (reply,) = arm.client.query(m.key, m.payload)
            assert decode_map(reply.payload, "reply")["ok"] is False, m
        else:
            arm.net.publish_attachment(m.key, m.payload, m.attachment)
        arm.net.pump()


def test_every_forged_message_is_refused_counted_and_not_applied():
    """Every forged message of every kind and flaw is refused and counted, and the arm goes on at rest as before."""
    arm = _Arm()
    arm.run(300)
    tip_before = arm.plant.sim.ee_pose()[0].copy()
    set_count = arm.orchestrator.set_count
    messages = list(Forger(arm.cfg.arm, 3, seed=3).campaign(6000, PART_KINDS))  # no client here for state, ee
    assert {m.kind for m in messages} == set(PART_KINDS) and {m.flaw for m in messages} == set(FLAWS)
    before = arm.refusals()
    _send(arm, messages)
    got = arm.refusals() - before
    assert got == expected_refusals(messages)
    distributions = arm.orchestrator.distributions
    arm.run(500)  # the arm goes on as before: at rest, scheduled
    assert np.linalg.norm(arm.plant.sim.ee_pose()[0] - tip_before) < 1e-4
    assert not any(arm.plant.sim.wrench) and arm.orchestrator.set_count == set_count
    assert arm.orchestrator.distributions >= distributions + 4
    distributed = [*arm.orchestrator.previous_rows, *arm.orchestrator.rows]
    assert all(
        a.core.row in distributed and all(r in distributed for r in a.core.pending) for a in arm.agents
    )  # no forged row taken


def test_the_campaign_is_reproducible_from_its_seed():
    """The same seed forges the same campaign, byte for byte, and another seed another one."""
    a = [(m.key, m.payload, m.attachment) for m in Forger("arm", 7, seed=11).campaign(500)]
    b = [(m.key, m.payload, m.attachment) for m in Forger("arm", 7, seed=11).campaign(500)]
    c = [(m.key, m.payload, m.attachment) for m in Forger("arm", 7, seed=12).campaign(500)]
    assert a == b and a != c


@pytest.mark.parametrize(
    "attachment, reason",
    [
        (bytes(3), "must be 8 bytes, got 3"),
        (bytes(12), "must be 8 bytes, got 12"),
        (MAX_STEP.to_bytes(8, "little"), "beyond the largest step"),
    ],
)
def test_a_malformed_stamp_is_never_read_as_no_stamp(attachment, reason):
    """A stamp of the wrong size or beyond the largest step is an error, never read as no stamp."""
    msg = received("k", b"", attachment)
    assert msg.stamp is None and reason in msg.stamp_error
    assert received("k", b"", (41).to_bytes(8, "little")) == Message("k", b"", 41)
    assert received("k", b"", None) == Message("k", b"")


def test_foreign_keys_share_one_counter():
    """Keys of joints the arm does not have cannot grow a part's counters without bound."""
    arm = _Arm()
    for j in range(100, 400):
        arm.net.publish_attachment(f"dic/arm/joint/{j}/cmd", b"\x00", None)
        arm.net.publish_attachment(f"dic/arm/joint/{j}/basis_angle", b"\x00", None)
    arm.net.pump()
    assert dict(arm.plant.rejections.counts) == {"dic/arm/joint/*/cmd": 300}
    assert dict(arm.orchestrator.rejections.counts) == {"dic/arm/joint/*/basis_angle": 300}
    assert "joint/399/cmd" in arm.plant.rejections.last_reason["dic/arm/joint/*/cmd"]


@pytest.mark.parametrize("mode, refused", [("lockstep", True), ("realtime", False)])
def test_a_lagging_agent_takes_its_peers_angles_in_real_time(mode, refused):
    """In real time an agent may lag the plant by tens of steps on a loaded machine (the soak saw 19); its
    peers' angles are then that far ahead of its newest sensing, and are real. In lockstep they cannot be."""
    from dicontrol.protocol.wire import Angle, encode_angle

    arm = _Arm(mode=mode)
    arm.run(100)
    through = arm.agents[0].bus.passed(arm.agents[0].sense_key)
    ahead = through + arm.cfg.decoupler_period_steps + 40
    arm.net.publish(arm.plant.keys.angle(1), encode_angle(Angle(ahead, ahead * arm.cfg.dt, 0.1, 0.0)), ahead)
    arm.net.pump()
    counted = arm.agents[0].rejections.counts.get(arm.plant.keys.angle(1), 0)
    assert counted == (1 if refused else 0)


def test_with_the_pd_loop_in_the_drives_every_forged_drive_command_is_refused_and_none_applied():
    """--pd-loop drive, lockstep in one process: forged drive commands (and every other part's kinds) are each
    refused and counted where expected; the arm stays where it was and its drives keep the agents' commands."""
    from dicontrol.launch.in_process import InProcessSystem

    system = InProcessSystem(resolve_config("planar3r", pd_loop="drive"))
    system.run(300)
    tip_before = system.plant.sim.ee_pose()[0].copy()
    parts = {"plant": system.plant, "orchestrator": system.orchestrator, **{a.name: a for a in system.agents}}

    def refusals():
        return Counter({(name, key): n for name, p in parts.items() for key, n in p.rejections.counts.items()})

    messages = list(Forger("arm", 3, seed=5).campaign(3000, DRIVE_PART_KINDS))
    assert "drive" in {m.kind for m in messages} and "cmd" not in {m.kind for m in messages}
    client = system.network.bus("fuzzer")
    before = refusals()
    for m in messages:
        if m.kind == "set":
            (reply,) = client.query(m.key, m.payload)
            assert decode_map(reply.payload, "reply")["ok"] is False, m
        else:
            system.network.publish_attachment(m.key, m.payload, m.attachment)
        system.network.pump()
    assert refusals() - before == expected_refusals(messages)
    assert sum(n for (part, key), n in (refusals() - before).items() if key.endswith("/drive")) > 300
    system.run(500)
    assert np.linalg.norm(system.plant.sim.ee_pose()[0] - tip_before) < 1e-4
    # in force, the command an agent sent a period ago; waiting for its step, the one it sent last
    assert all(system.plant.drive_pending[i] == {a.drive_stamp: a.last_drive} for i, a in enumerate(system.agents))
    assert system.plant.late_commands == [0, 0, 0]
