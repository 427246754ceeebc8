"""Separate hosts without containers: router, plant and agents each in a Linux network namespace of its
own, with its own address on a bridge (veth pairs, made and removed here), nothing on loopback.

The bridge sits in a namespace of its own too, so the test's traffic never touches the machine's
interfaces. The parts are Zenoh clients of the router at 10.x.y.1; a static-stiffness check across
them pushes the tip with 5 N and compares the displacement with K_x^-1 F. This kernel has no netem,
so the links are impaired by the bus layer (a 5 ms delay on every peer angle link).
"""

import json
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dicontrol.config.impairments import parse_rule
from dicontrol.security.profile import config_file
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


@pytest.fixture
def hosts():
    """Three hosts (h1 router + orchestrator, h2 plant, h3 agents) on a bridge: {name: (netns, address)}."""
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.skip("needs iproute2 and root to make network namespaces")
    tag = f"dic{os.getpid() % 100000}"
    subnet = f"10.{random.randint(100, 250)}.{random.randint(0, 250)}"
    switch = f"{tag}sw"
    made = []
    try:
        probe = _ip("netns", "add", switch, check=False)
        if probe.returncode != 0:
            pytest.skip(f"cannot make network namespaces here: {probe.stderr.strip()}")
        made.append(switch)
        _ip("-n", switch, "link", "add", "br0", "type", "bridge")
        _ip("-n", switch, "link", "set", "br0", "up")
        out = {}
        for i, name in enumerate(("h1", "h2", "h3"), start=1):
            ns = f"{tag}{name}"
            _ip("netns", "add", ns)
            made.append(ns)
            _ip("link", "add", f"{tag}{name}a", "type", "veth", "peer", "name", f"{tag}{name}b")
            _ip("link", "set", f"{tag}{name}a", "netns", ns)
            _ip("link", "set", f"{tag}{name}b", "netns", switch)
            _ip("-n", ns, "link", "set", f"{tag}{name}a", "name", "eth0")
            _ip("-n", ns, "addr", "add", f"{subnet}.{i}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", switch, "link", "set", f"{tag}{name}b", "master", "br0")
            _ip("-n", switch, "link", "set", f"{tag}{name}b", "up")
            out[name] = (ns, f"{subnet}.{i}")
        yield out
    finally:
        for ns in reversed(made):
            _ip("netns", "del", ns, check=False)


def _in(ns, *args, log=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        ["ip", "netns", "exec", ns, sys.executable, *args],
        env=env,
        cwd=ROOT,
        stdout=log,
        stderr=subprocess.STDOUT if log else None,
        stdin=subprocess.DEVNULL,
    )


def _check_across(hosts, tmp_path, secure=None):
    """Start the parts on the three hosts, push the tip from h1; return the measurement and the parts' log."""
    h1, a1 = hosts["h1"]
    h2, h3 = hosts["h2"][0], hosts["h3"][0]
    endpoint = f"{'tls' if secure else 'tcp'}/{a1}:7447"
    # Lockstep: the check is of the stiffness across hosts, the same on a loaded machine (in real time a
    # loaded one brakes or lags the arm, which tests/integration/test_faults_realtime.py is about).
    cfg = resolve_config("planar3r", impairments=(parse_rule("angle:delay=5ms").to_dict(),))

    def role(name):
        return [] if secure is None else ["--zenoh-config", str(config_file(secure, cfg.arm, name))]

    log = open(tmp_path / "parts.log", "w")
    dic = ["-m", "dicontrol.cli.main"]
    procs = [_in(h1, *dic, "router", "--listen", endpoint, *role("router"), log=log)]
    try:
        time.sleep(1.5)
        procs.append(
            _in(
                h1,
                *dic,
                "orchestrator",
                "--robot",
                "planar3r",
                "--impair",
                "angle:delay=5ms",
                "--connect",
                endpoint,
                *role("orchestrator"),
                log=log,
            )
        )  # deploy/README.md's commands
        procs.append(_in(h2, *dic, "plant", "--connect", endpoint, *role("plant"), log=log))
        procs += [
            _in(h3, *dic, "agent", "--joint", str(i), "--connect", endpoint, *role(f"agent{i}"), log=log)
            for i in range(3)
        ]
        measure = subprocess.run(
            [
                "ip",
                "netns",
                "exec",
                h1,
                sys.executable,
                str(ROOT / "tests/integration/measure_tip.py"),
                endpoint,
                "5.0",
                *([] if secure is None else [str(config_file(secure, cfg.arm, "operator"))]),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
            cwd=ROOT,
        )
        assert measure.returncode == 0, measure.stderr[-2000:] + (tmp_path / "parts.log").read_text()[-3000:]
        result = json.loads(measure.stdout.strip().splitlines()[-1])
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    return cfg, result, (tmp_path / "parts.log").read_text()


def test_a_static_stiffness_check_across_three_hosts(hosts, tmp_path):
    """Across three hosts every part is alive and the tip moves K_x^-1 F within 5 %, nothing on loopback."""
    cfg, result, text = _check_across(hosts, tmp_path)
    assert result["alive"] == ["agent0", "agent1", "agent2", "orchestrator", "plant"]
    dx = result["displacement"][0]
    print(f"\nacross three namespaces: {dx * 1e3:.2f} mm for the {5.0 / cfg.stiffness[0] * 1e3:.2f} mm of K_x^-1 F")
    assert dx == pytest.approx(5.0 / cfg.stiffness[0], rel=0.05)
    assert "127.0.0.1" not in text  # nothing was on loopback


def test_the_secure_profile_across_three_hosts(hosts, tmp_path):
    """`dic certs --host <router's address>`, each part with its own role's file, TLS between the hosts."""
    from dicontrol.security.profile import make_profile

    certs = tmp_path / "certs"
    make_profile(certs, hosts=(hosts["h1"][1],))
    cfg, result, text = _check_across(hosts, tmp_path, secure=certs)
    assert result["alive"] == ["agent0", "agent1", "agent2", "orchestrator", "plant"]
    assert result["displacement"][0] == pytest.approx(5.0 / cfg.stiffness[0], rel=0.05)
    assert "INSECURE" not in text
