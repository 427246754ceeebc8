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
