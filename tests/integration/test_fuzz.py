"""`dic fuzz` on real processes over Zenoh: forged messages on every key, each refused, counted, none applied.

The short version of the README's campaign (100,000 messages on panda); the same campaign on the
in-memory bus is tests/fuzz/test_fuzz_in_memory.py.
"""

import pytest

from dicontrol.fuzz.campaign import run_fuzz, summary
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


# Over Zenoh with the drives (their drive commands, and every key both splits share); the agent split's cmd key
# is fuzzed on the in-memory bus (tests/fuzz/test_fuzz_in_memory.py), through the same validation.
@pytest.mark.parametrize("pd_loop, command", [("drive", "drive")])
def test_a_short_campaign_passes_every_check(tmp_path, pd_loop, command):
    """With either split: the plant's command key (cmd, or the drive commands) forged over Zenoh with the rest."""
    result = run_fuzz(resolve_config("planar3r", pd_loop=pd_loop), tmp_path, messages=2000, seed=5)
    print("\n".join(summary(result)))
    assert result["checks"] and all(result["checks"].values()), result["mismatched"]
    assert sum(result["counted"].values()) == sum(result["expected"].values()) > 2000  # angles reach 2 peers
    assert {
        "sense",
        command,
        "angle",
        "basis_angle",
        "gains",
        "wrench",
        "set",
        "state",
        "ee",
        "external_torque",
    } == set(result["sent"])
    assert any(
        k == "orchestrator dic/arm/joint/*/basis_angle"
        or k.startswith("orchestrator dic/arm/joint/")
        and k.endswith("/basis_angle")
        for k in result["counted"]
    )
    assert any(k.startswith("plant dic/arm/joint/") and k.endswith(f"/{command}") for k in result["counted"])
    assert any(k.startswith("client ") for k in result["counted"])  # the campaign's own client refused too
    assert (tmp_path / "fuzz.json").exists()


def test_under_the_secure_profile_only_each_keys_owner_reaches_a_part(tmp_path):
    """`dic fuzz --secure` (planar2r, drives, 200 messages each under every role's credentials): the parts count
    exactly the refusals of the messages sent by the roles owning their keys, so no stranger's reached a part;
    only the operator's and the bridge's `dic set` requests were answered; every part survives the viewer's
    100 MB query; a second orchestrator and a second plant with their own files exit 2; every check passes. A
    role that owns nothing (the viewer) had none of its messages counted."""
    result = run_fuzz(resolve_config("planar2r", pd_loop="drive"), tmp_path, messages=200, seed=7, secure=True)
    print("\n".join(summary(result)))
    assert result["checks"] and all(result["checks"].values()), (result["checks"], result["mismatched"])
    roles = result["roles"]
    assert set(roles) == {"orchestrator", "plant", "agent0", "agent1", "operator", "viewer", "ros2-bridge"}
    assert roles["viewer"]["owned"] == 0 and all(roles[r]["owned"] > 0 for r in ("plant", "agent0", "operator"))
    asked = {r for r, v in roles.items() if v["set_answered"]}
    assert asked == {"operator", "ros2-bridge"}
    # what the owners' sends must make the parts refuse: less than what the seven roles together sent
    assert 0 < sum(result["expected"].values()) == sum(result["counted"].values())
    assert result["duplicate_exit_codes"] == {"orchestrator": 2, "plant": 2}
