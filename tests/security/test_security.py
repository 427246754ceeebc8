"""The secure profile's files: certificates, passwords, access rules, each role's Zenoh configuration."""

import ipaddress
import json
import stat
import subprocess
import sys

import pytest
import zenoh
from cryptography import x509
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from dicontrol.common.errors import DicError
from dicontrol.security.access_rules import access_control
from dicontrol.security.profile import MAX_JOINTS, make_profile, tls_endpoint


@pytest.fixture(scope="module")
def profile(tmp_path_factory):
    out = tmp_path_factory.mktemp("certs")
    make_profile(out, hosts=("127.0.0.1", "localhost", "10.0.0.5", "arm-host"))
    return out


def test_every_role_has_a_certificate_of_the_ca_named_after_it_for_every_host(profile):
    """Every role's certificate is issued by the CA, named after the role, its key private; the router's alone is
    valid for a TLS server, and for every host; a client's names no host."""
    ca = x509.load_pem_x509_certificate((profile / "ca.pem").read_bytes())
    for role in ("router", "orchestrator", "plant", "agent0", f"agent{MAX_JOINTS - 1}", "operator", "viewer"):
        cert = x509.load_pem_x509_certificate((profile / f"{role}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == role
        assert cert.issuer == ca.subject
        cert.verify_directly_issued_by(ca)
        assert stat.S_IMODE((profile / f"{role}.key").stat().st_mode) == 0o600
        # only the router's serves TLS; every role's is a TLS client's
        usage = set(cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value)
        serves = {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH}
        assert usage == (serves if role == "router" else {ExtendedKeyUsageOID.CLIENT_AUTH}), role
        if role != "router":  # a client's certificate names no host
            with pytest.raises(x509.ExtensionNotFound):
                cert.extensions.get_extension_for_class(x509.SubjectAlternativeName)
            continue
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert san.get_values_for_type(x509.IPAddress) == [
            ipaddress.ip_address("127.0.0.1"),
            ipaddress.ip_address("10.0.0.5"),
        ]
        assert san.get_values_for_type(x509.DNSName) == ["localhost", "arm-host"]


def test_passwords_are_per_role_private_and_in_each_roles_config(profile):
    """Each role has a password of its own, kept private and written into that role's Zenoh configuration."""
    users = dict(line.split(":", 1) for line in (profile / "users.txt").read_text().splitlines())
    assert "router" not in users and len(set(users.values())) == len(users) >= MAX_JOINTS + 4
    assert stat.S_IMODE((profile / "users.txt").stat().st_mode) == 0o600
    agent3 = json.loads((profile / "agent3.json5").read_text())
    assert agent3["transport"]["auth"]["usrpwd"] == {"user": "agent3", "password": users["agent3"]}
    assert "access_control" not in agent3
    router = json.loads((profile / "router.json5").read_text())
    assert router["transport"]["auth"]["usrpwd"]["dictionary_file"].endswith("users.txt")
    # the router listens where its file says, on TLS at the first host, not on Zenoh's every-interface TCP default
    assert router["listen"]["endpoints"] == ["tls/127.0.0.1:7447"] and agent3["listen"]["endpoints"] == []
    for role in ("router", "agent3", "operator"):
        zenoh.Config.from_file(str(profile / f"{role}.json5"))  # Zenoh itself accepts every file


def test_each_key_has_its_writers_only():
    """The access rules deny by default and let each key be put only by the roles that write it."""
    acl = access_control(3)
    rules = {r["id"]: r for r in acl["rules"]}
    policies = {p["id"]: p for p in acl["policies"]}
    assert acl["default_permission"] == "deny"

    def puts(role):
        return sorted(
            k
            for rid in policies.get(role, {"rules": []})["rules"]
            for k in rules[rid]["key_exprs"]
            if "put" in rules[rid]["messages"]
        )

    assert puts("agent1") == [
        "dic/*/joint/1/angle",
        "dic/*/joint/1/basis_angle",
        "dic/*/joint/1/cmd",
        "dic/*/joint/1/drive",
        "dic/*/joint/1/external_torque",
        "dic/*/log/agent1",
        "dic/*/stats/agent1/final",
    ]
    assert "dic/*/orchestrator/wrench_estimate" in puts("orchestrator") and "dic/*/plant/contact" in puts("plant")
    assert puts("operator") == [
        "*/**/equilibrium_pose/geometry_msgs::msg::dds_::PoseStamped_/*",
        "*/**/wrench/geometry_msgs::msg::dds_::WrenchStamped_/*",
        "dic/*/plant/step_limit",
        "dic/*/plant/wrench",
    ]
    bridge = puts("ros2-bridge")  # its ROS topics out, and what ROS sends it put as the operator would
    assert "dic/*/plant/wrench" in bridge and "*/**/joint_states/sensor_msgs::msg::dds_::JointState_/*" in bridge
    assert not any(k.startswith("dic/") and k not in ("dic/*/plant/wrench", "dic/*/log/ros2-bridge") for k in bridge)
    assert "dic/*/joint/*/gains" in puts("orchestrator") and "dic/*/joint/*/sense" in puts("plant")
    assert "viewer" not in policies  # read only: the common rules
    everyone = [rules[r] for r in policies["everyone"]["rules"]]
    assert all("put" not in r["messages"] or r["flows"] == ["egress"] for r in everyone)
    ask = rules["ask"]["key_exprs"]
    assert "dic/*/orchestrator/set" not in ask and rules["operator-query"]["key_exprs"] == ["dic/*/orchestrator/set"]


def test_dic_certs_makes_a_profile_and_refuses_to_overwrite_one(tmp_path):
    """dic certs makes a profile, refuses with exit 2 to overwrite one, and makes a new one with --force."""
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "dicontrol.cli.main", "certs", "--out", str(out)]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert first.returncode == 0 and "operator" in first.stdout, first.stderr
    ca = (out / "ca.pem").read_bytes()
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "already holds a secure profile" in again.stderr
    assert (out / "ca.pem").read_bytes() == ca
    forced = subprocess.run([*cmd, "--force"], capture_output=True, text=True, timeout=60)
    assert forced.returncode == 0 and (out / "ca.pem").read_bytes() != ca


def test_the_secure_profile_speaks_tls_only():
    """A secure endpoint is always TLS: a TCP one is turned into TLS, and any other protocol is refused."""
    assert tls_endpoint("tcp/127.0.0.1:7447") == "tls/127.0.0.1:7447" == tls_endpoint("tls/127.0.0.1:7447")
    with pytest.raises(DicError, match="tcp/HOST:PORT or tls/HOST:PORT"):
        tls_endpoint("udp/127.0.0.1:7447")
