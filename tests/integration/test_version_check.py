"""A real `dic agent` process refuses an orchestrator with another model file, naming both hashes."""

import subprocess
import sys

import pytest

from dicontrol.bus.zenoh_bus import BusOptions, open_session
from dicontrol.launch.launcher import free_tcp_endpoint
from dicontrol.model.mujoco_model import model_sha256
from dicontrol.model.robots import get_robot
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import PROTOCOL_VERSION, encode_map
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_an_agent_refuses_an_orchestrator_with_another_model():
    """An agent served another model's hash exits 2 naming the served hash and its own."""
    endpoint = free_tcp_endpoint()
    router = open_session(BusOptions(connect=(), listen=(endpoint,), mode="router"))
    served = {**resolve_config("planar3r").to_dict(), "protocol": PROTOCOL_VERSION, "model_sha256": "0" * 64}
    key = Keys("arm").config
    queryable = router.declare_queryable(key, lambda query: query.reply(key, encode_map(served)))
    try:
        res = subprocess.run(
            [sys.executable, "-m", "dicontrol.cli.main", "agent", "--joint", "0", "--connect", endpoint],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        queryable.undeclare()
        router.close()
    assert res.returncode == 2, res.stderr[-2000:]
    assert "the orchestrator's model of planar3r has SHA-256 '" + "0" * 64 in res.stderr
    assert model_sha256(get_robot("planar3r")) in res.stderr
