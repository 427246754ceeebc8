"""Launching fails fast: a part that exits while the system starts is named at once, with the log."""

import socket
import time

import pytest

from dicontrol.common.errors import DicError
from dicontrol.experiments.harness import launched
from dicontrol.launch import launcher
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_a_part_that_cannot_listen_fails_the_launch_at_once_naming_it(tmp_path, monkeypatch):
    """agent1 is told to listen on a port something else holds (as when two agents once drew one port):
    the launch fails within seconds naming the part and the log, not the experiment after a 60 s wait."""
    real = launcher.free_tcp_endpoints
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        held = f"tcp/127.0.0.1:{holder.getsockname()[1]}"

        def with_agent1_on_the_held_port(n, host="127.0.0.1"):
            ports = real(n, host)
            return ports if n < 3 else [*ports[:2], held, *ports[3:]]  # [plant, agent0, agent1, ...]

        monkeypatch.setattr(launcher, "free_tcp_endpoints", with_agent1_on_the_held_port)
        start = time.monotonic()
        with pytest.raises(
            DicError,
            match=r"agent1 exited \(exit code \d+\) instead of listening on "
            r"tcp/127\.0\.0\.1:\d+; see .*system\.log",
        ):
            with launched(resolve_config("planar3r"), tmp_path, "held port"):
                pass
        took = time.monotonic() - start
    assert took < 40.0, took
    assert "Address already in use" in (tmp_path / "system.log").read_text()
