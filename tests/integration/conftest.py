"""Integration tests launch the real processes and a real Zenoh router on loopback."""

import pytest

from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import free_tcp_endpoint, launch
from orchestrator.resolve import resolve_config


@pytest.fixture
def running_system(tmp_path):
    """A planar3r system running without a time limit, and a client connected to it."""
    cfg = resolve_config("planar3r")
    endpoint = free_tcp_endpoint()
    log_path = tmp_path / "system.log"
    system = launch(cfg, endpoint, log_path=log_path)
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), cfg.arm, 3) as client:

            def check():
                assert not system.exited(), f"parts exited while starting: {system.exited()}; see {log_path}"

            client.wait_pair(50, 60.0, check)  # every agent is up and answering
            yield cfg, system, client, endpoint
    finally:
        codes = system.stop()
        print(log_path.read_text()[-3000:])
        assert all(c == 0 for c in codes.values()), codes
