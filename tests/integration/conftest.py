"""Integration tests launch the real processes and a real Zenoh router on loopback."""

import pytest

from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import free_tcp_endpoint, launch
from orchestrator.resolve import resolve_config


def _running(folder):
    """Launch planar3r without a time limit, logging into ``folder``; yield (cfg, system, client, endpoint)."""
    cfg = resolve_config("planar3r")
    endpoint = free_tcp_endpoint()
    log_path = folder / "system.log"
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


@pytest.fixture
def running_system(tmp_path):
    """A planar3r system running without a time limit, and a client connected to it."""
    yield from _running(tmp_path)


@pytest.fixture(scope="module")
def running_system_of_module(tmp_path_factory):
    """One planar3r system for every test of a module, in the module's order: for tests that each leave it as
    the next one expects (a launch costs about 3 s)."""
    yield from _running(tmp_path_factory.mktemp("system"))
