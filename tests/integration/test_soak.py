"""`dic soak` on real processes in real time: every part's memory sampled, flat over a short run.

The short version of the README's 10-minute soak.
"""

import pytest

from experiments.soak import run_soak, summary
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_a_short_soak_samples_every_part_and_finds_memory_flat(tmp_path):
    from dataclasses import replace

    cfg = replace(resolve_config("planar3r"), mode="realtime")
    result = run_soak(cfg, tmp_path, minutes=0.3, sample_s=1.0)
    print("\n".join(summary(result)))
    assert result["samples"] >= 12 and result["steps"] > 5000
    assert set(result["memory"]) == {"router", "orchestrator", "plant", "agent0", "agent1", "agent2"}
    assert all(result["checks"].values()), result["memory"]
    assert (tmp_path / "soak.png").stat().st_size > 10_000
