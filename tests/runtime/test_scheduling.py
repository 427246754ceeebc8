"""The scheduling each part asks for at normal priority, checked in a fresh process (it changes the caller's)."""

import json
import os
import subprocess
import sys

import pytest

PROBE = """
import ctypes, json, os, sys, threading
from dicontrol.runtime.scheduling import apply_scheduling
granted = apply_scheduling(sys.argv[1], None, None)
def probe():
    return {"batch": os.sched_getscheduler(0) == os.SCHED_BATCH,
            "slack_ns": ctypes.CDLL(None).prctl(30, 0, 0, 0, 0)}  # PR_GET_TIMERSLACK
later = {}
# A thread started afterwards, as Zenoh's are when its session opens, inherits both.
thread = threading.Thread(target=lambda: later.update(probe()))
thread.start()
thread.join()
print(json.dumps({"granted": granted, **probe(), "thread": later}))
"""


def _probe(part: str, **env: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", PROBE, part],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **env},
        timeout=60,
    )
    return json.loads(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="SCHED_BATCH and prctl are Linux's")
def test_agents_take_sched_batch_and_the_plant_a_fine_timer_unless_told_not_to():
    """Agents take SCHED_BATCH and the plant a 1 ns timer slack; with DIC_SCHED=normal both keep the OS's own."""
    # A part that takes neither setting: the OS's own, as the test process has them.
    orchestrator = _probe("orchestrator")
    assert not orchestrator["batch"] and orchestrator["granted"]["policy"] == "normal"
    default_slack = orchestrator["slack_ns"]
    assert default_slack > 1  # Linux's default is 50 us (a test already at 1 ns would make the checks say nothing)
    agent = _probe("agent2")
    if "batch_refused" in agent["granted"]:
        pytest.skip(f"this sandbox refuses SCHED_BATCH: {agent['granted']['batch_refused']}")
    assert agent["batch"] and agent["granted"]["policy"] == "batch"
    assert agent["thread"]["batch"]
    assert agent["slack_ns"] == default_slack  # only the plant sleeps to a deadline
    plant = _probe("plant")
    assert not plant["batch"]
    assert plant["slack_ns"] == 1 and plant["granted"]["timer_slack_ns"] == 1
    assert plant["thread"]["slack_ns"] == 1
    untouched = _probe("agent2", DIC_SCHED="normal")
    assert not untouched["batch"] and "DIC_SCHED" in untouched["granted"]["policy"]
    assert _probe("plant", DIC_SCHED="normal")["slack_ns"] == default_slack
