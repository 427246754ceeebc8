"""`--pd-loop auto`, the command line's default: the agent split in lockstep whatever the machine, and in real time
only where every agent and the plant get a core; the cores counted from the affinity and the cgroup's quota."""

import logging

from dicontrol.cli.main import build_parser_and_commands
from dicontrol.config import pd_loop_choice
from dicontrol.config.pd_loop_choice import choose_pd_loop, quota_cores
from dicontrol.options.system_options import config_from_args


def test_lockstep_is_always_the_agent_split_and_real_time_needs_a_core_per_busy_process():
    """Lockstep: agent on 1 core or 64; real time: agent from joints + 1 cores on, drive below, each with its reason."""
    assert choose_pd_loop("lockstep", 7, 1)[0] == choose_pd_loop("lockstep", 7, 64)[0] == "agent"
    assert choose_pd_loop("realtime", 7, 8) == (
        "agent",
        "real time with 8 usable cores for the 8 processes woken every control step",
    )
    split, why = choose_pd_loop("realtime", 7, 2)
    assert split == "drive" and "2 usable core(s) for the 8 processes" in why
    assert choose_pd_loop("realtime", 2, 2)[0] == "drive" and choose_pd_loop("realtime", 2, 3)[0] == "agent"


def test_the_cgroup_quota_counts_its_cores_rounded_up_and_max_is_no_quota(tmp_path, monkeypatch):
    """cpu.max "150000 100000" allows 2 cores, "max 100000" none; usable_cores takes the smaller of it and the
    affinity."""
    assert quota_cores("150000 100000") == 2 and quota_cores("100000 100000") == 1
    assert quota_cores("max 100000") is None and quota_cores("garbage") is None
    cpu_max = tmp_path / "cpu.max"
    cpu_max.write_text("100000 100000\n")
    monkeypatch.setattr(pd_loop_choice, "CGROUP_CPU_MAX", cpu_max)
    assert pd_loop_choice.usable_cores() == 1
    cpu_max.write_text("max 100000\n")
    monkeypatch.setattr(pd_loop_choice.os, "sched_getaffinity", lambda pid: {0, 1, 2})
    assert pd_loop_choice.usable_cores() == 3


def test_the_command_line_chooses_logs_and_keeps_a_split_given(monkeypatch, caplog):
    """No --pd-loop (or auto): the choice for the mode and the arm, logged; --pd-loop agent or drive: as given."""
    parser, _ = build_parser_and_commands()
    monkeypatch.setattr("dicontrol.options.system_options.usable_cores", lambda: 2)
    with caplog.at_level(logging.INFO, logger="dic"):
        realtime = config_from_args(parser.parse_args(["up", "--robot", "panda", "--mode", "realtime"]))
    assert realtime.pd_loop == "drive" and "--pd-loop auto: drive (real time with 2 usable core(s)" in caplog.text
    lockstep = config_from_args(parser.parse_args(["up", "--robot", "panda", "--pd-loop", "auto"]))
    given = config_from_args(parser.parse_args(["up", "--robot", "panda", "--mode", "realtime", "--pd-loop", "agent"]))
    assert lockstep.pd_loop == "agent" and given.pd_loop == "agent"
    monkeypatch.setattr("dicontrol.options.system_options.usable_cores", lambda: 8)
    assert config_from_args(parser.parse_args(["up", "--robot", "panda", "--mode", "realtime"])).pd_loop == "agent"
