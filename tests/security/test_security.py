"""The secure profile's files: certificates, passwords, access rules, each role's Zenoh configuration."""

import ipaddress
import json
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import zenoh
from cryptography import x509
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from dicontrol.bus.zenoh_bus import MAX_MESSAGE_BYTES
from dicontrol.common.errors import DicError
from dicontrol.security.access_rules import access_control
from dicontrol.security.profile import MAX_JOINTS, make_profile, tls_endpoint


@pytest.fixture(scope="module")
def profile(tmp_path_factory):
    out = tmp_path_factory.mktemp("certs")
    make_profile(out, hosts=("127.0.0.1", "localhost", "10.0.0.5", "arm-host"), arms=("left", "right"))
    return out


def test_every_role_has_a_certificate_of_the_ca_named_after_it_for_every_host(profile):
    """Every role's certificate, once per arm, is issued by the CA, named ``<role>@<arm>``, its key private; the
    router's (one for every arm) alone is valid for a TLS server, and for every host; a client's names no host."""
    ca = x509.load_pem_x509_certificate((profile / "ca.pem").read_bytes())
    roles = ("router", "orchestrator", "plant", "agent0", f"agent{MAX_JOINTS - 1}", "operator", "viewer")
    for role, arm in [(r, a) for a in ("left", "right") for r in roles]:
        folder = profile if role == "router" else profile / arm
        cert = x509.load_pem_x509_certificate((folder / f"{role}.pem").read_bytes())
        name = "router" if role == "router" else f"{role}@{arm}"
        assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == name
        assert cert.issuer == ca.subject
        cert.verify_directly_issued_by(ca)
        assert stat.S_IMODE((folder / f"{role}.key").stat().st_mode) == 0o600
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
    """Each role of each arm has a password of its own, kept private and written into that role's Zenoh
    configuration under its user name ``<role>@<arm>``; every role's caps the size of a message it receives."""
    users = dict(line.split(":", 1) for line in (profile / "users.txt").read_text().splitlines())
    assert "router" not in users and len(set(users.values())) == len(users) == 2 * (MAX_JOINTS + 5)
    assert stat.S_IMODE((profile / "users.txt").stat().st_mode) == 0o600
    agent3 = json.loads((profile / "right" / "agent3.json5").read_text())
    assert agent3["transport"]["auth"]["usrpwd"] == {"user": "agent3@right", "password": users["agent3@right"]}
    assert agent3["transport"]["link"]["tls"]["connect_certificate"] == str(
        (profile / "right" / "agent3.pem").resolve()
    )
    assert "access_control" not in agent3
    router = json.loads((profile / "router.json5").read_text())
    assert router["transport"]["auth"]["usrpwd"]["dictionary_file"].endswith("users.txt")
    # the router listens where its file says, on TLS at the first host, not on Zenoh's every-interface TCP default
    assert router["listen"]["endpoints"] == ["tls/127.0.0.1:7447"] and agent3["listen"]["endpoints"] == []
    # the router, and every role, drops a message over the cap while receiving it (test_message_cap.py)
    for conf in (router, agent3):
        assert conf["transport"]["link"]["rx"]["max_message_size"] == MAX_MESSAGE_BYTES
    for path in ("router.json5", "left/agent3.json5", "right/operator.json5"):
        zenoh.Config.from_file(str(profile / path))  # Zenoh itself accepts every file


def test_each_key_has_its_writers_only_and_each_arm_its_own_roles():
    """The access rules deny by default and let each key be put only by the roles that write it, each role's
    rules naming its own arm's keys only (never ``dic/*/``); the ROS 2 keys, which name no arm, are the only
    shared ones."""
    acl = access_control(("left", "right"), 3)
    rules = {r["id"]: r for r in acl["rules"]}
    policies = {p["id"]: p for p in acl["policies"]}
    assert acl["default_permission"] == "deny"

    def keys(policy, message="put"):
        return sorted(
            k
            for rid in policies.get(policy, {"rules": []})["rules"]
            for k in rules[rid]["key_exprs"]
            if message in rules[rid]["messages"] and rules[rid]["permission"] == "allow"
        )

    assert keys("agent1@left") == [
        "dic/left/joint/1/angle",
        "dic/left/joint/1/basis_angle",
        "dic/left/joint/1/cmd",
        "dic/left/joint/1/drive",
        "dic/left/joint/1/external_torque",
        "dic/left/log/agent1",
        "dic/left/stats/agent1/final",
    ]
    assert "dic/right/orchestrator/wrench_estimate" in keys("orchestrator@right")
    assert "dic/left/plant/contact" in keys("plant@left")
    assert keys("operator@right") == [
        "*/**/equilibrium_pose/geometry_msgs::msg::dds_::PoseStamped_/*",
        "*/**/wrench/geometry_msgs::msg::dds_::WrenchStamped_/*",
        "dic/right/plant/step_limit",
        "dic/right/plant/wrench",
    ]
    bridge = keys("ros2-bridge@left")  # its ROS topics out, and what ROS sends it put as the operator would
    assert "dic/left/plant/wrench" in bridge and "*/**/joint_states/sensor_msgs::msg::dds_::JointState_/*" in bridge
    assert not any(
        k.startswith("dic/") and k not in ("dic/left/plant/wrench", "dic/left/log/ros2-bridge") for k in bridge
    )
    assert "viewer@left" not in policies  # read only: the common rules
    everyone = [rules[r] for r in policies["everyone@left"]["rules"]]
    assert all("put" not in r["messages"] or r["flows"] == ["egress"] for r in everyone)
    assert "dic/left/orchestrator/set" not in rules["ask@left"]["key_exprs"]
    assert rules["operator@left-query"]["key_exprs"] == ["dic/left/orchestrator/set"]
    # every rule names one arm's keys, or the ROS 2 keys; the subjects of one arm are named for it alone
    for rule in acl["rules"]:
        for k in rule["key_exprs"]:
            assert k.startswith(("dic/left/", "dic/right/", "*/**/", "@ros2_lv/")) and not k.startswith("dic/*"), k
    for subject in acl["subjects"]:
        arm = subject["id"].rsplit("@", 1)[1]
        assert all(n.endswith(f"@{arm}") for n in subject["usernames"] + subject["cert_common_names"])
    for policy in acl["policies"]:
        arm = policy["id"].rsplit("@", 1)[1]
        allowed = [rid for rid in policy["rules"] if rules[rid]["permission"] == "allow"]
        dic_keys = [k for rid in allowed for k in rules[rid]["key_exprs"] if k.startswith("dic/")]
        assert dic_keys and all(k.startswith(f"dic/{arm}/") for k in dic_keys), policy["id"]


def test_a_profile_refuses_an_arm_id_that_would_break_its_keys_or_names(tmp_path):
    """An arm id with a character outside letters, digits, '_' and '-' (it names keys, user names and a folder)
    is refused before anything is written; a role of an arm the profile lacks is refused naming the arms it has."""
    from dicontrol.security.profile import config_file

    for bad in ("a:b", "a@b", "a b", "$x", ""):
        with pytest.raises(DicError, match="letters, digits"):
            make_profile(tmp_path / "bad", arms=(bad,))
        assert not (tmp_path / "bad").exists()
    make_profile(tmp_path / "one", arms=("left",))
    assert config_file(tmp_path / "one", "left", "plant") == tmp_path / "one" / "left" / "plant.json5"
    with pytest.raises(DicError, match=r"has the arms left only.*--force --arm left --arm right"):
        config_file(tmp_path / "one", "right", "plant")


def test_dic_certs_makes_a_profile_and_refuses_to_overwrite_one(tmp_path):
    """dic certs makes a profile, refuses with exit 2 to overwrite one, and makes a new one with --force."""
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "dicontrol.cli.main", "certs", "--out", str(out)]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert first.returncode == 0 and "for arm arm:" in first.stdout, first.stderr
    assert (out / "arm" / "operator.json5").is_file()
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


def test_ros_shaped_puts_into_another_arm_and_bridge_node_collisions_are_refused():
    """The operator's and the bridge's ROS topic patterns would match keys under dic/<other arm>/, so each has a deny
    rule for every other arm of the profile (none with one arm); two arm ids that give one bridge node name are
    refused before anything is written."""
    acl = access_control(("left", "right"), 3)
    rules = {r["id"]: r for r in acl["rules"]}
    for name in ("operator@left", "ros2-bridge@left"):
        deny = rules[f"{name}-no-other-arm"]
        assert deny["permission"] == "deny" and deny["messages"] == ["put"] and deny["key_exprs"] == ["dic/right/**"]
    assert rules["ros2-bridge@right-ros-alive"]["key_exprs"] == [
        "@ros2_lv/*/*/*/*/*/*/*/dic_right",
        "@ros2_lv/*/*/*/*/*/*/*/dic_right/**",
    ]
    assert not any(r["id"].endswith("-no-other-arm") for r in access_control(("arm",), 3)["rules"])
    with pytest.raises(DicError, match="same ROS 2 bridge node, dic_a_b"):
        make_profile(Path("/nonexistent-never-written"), arms=("a-b", "a_b"))
