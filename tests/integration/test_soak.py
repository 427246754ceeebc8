"""`dic soak` on real processes in real time: every part's memory sampled, the run's checks.

The short version of the README's 10-minute soak: a smoke test, too short to judge memory.
"""

import pytest

from dicontrol.experiments.soak import run_soak, summary
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_a_short_soak_samples_every_part_and_passes_its_run_checks(tmp_path):
    """A short soak samples every part's memory and passes every check but the memory one, which needs the long run."""
    from dataclasses import replace

    # On its drives (--pd-loop drive): with each joint's PD in its agent, two cores running six processes in
    # real time let a share of the 1 kHz commands arrive late, and a load step then and again drives a joint
    # past its velocity limit into a safe stop (docs/robustness.md): a fact of the machine, not of the soak.
    cfg = replace(resolve_config("planar3r", pd_loop="drive"), mode="realtime")
    result = run_soak(cfg, tmp_path, minutes=0.15, sample_s=1.0)
    print("\n".join(summary(result)))
    assert result["samples"] >= 6 and result["steps"] > 5000
    assert set(result["memory"]) == {"router", "orchestrator", "plant", "agent0", "agent1", "agent2"}
    # 9 s is all start-up (the loop statistics' windows alone take 20 s to fill): the memory check is for
    # the 10-minute run (README) and tested on its own in tests/experiments/test_soak.py; every other check must
    # pass here.
    assert all(ok for name, ok in result["checks"].items() if "memory" not in name), result["checks"]
    assert result["steps_per_s"] > 950 and result["safe_stop"] is None
    assert result["rejected"].keys() >= {"plant", "orchestrator", "agent0"}  # every part's refusals, as counted
    assert (tmp_path / "soak.png").stat().st_size > 10_000
