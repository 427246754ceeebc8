"""`dic fuzz`: a seeded campaign of forged messages on a launched arm, and what it did to the arm.

The arm is launched (lockstep, at rest under gravity, no wrench), a Zenoh client of the router puts
the forged messages (dicontrol/fuzz/forge.py) on every key a part listens on, and queries
``orchestrator/set`` with forged requests. Then the campaign passes only if

- every part is alive (its process running, its liveliness token there);
- every part counted, key by key, exactly the messages it had to refuse (its ``stats/<part>``
  ``rejected`` counts, before against after);
- nothing was applied: the tip stayed where it was, the plant's wrench is zero, the orchestrator
  accepted no ``dic set`` (its ``set_count``) and the decoupler is as it was.

Each part's resident memory before and after is reported beside it (from /proc).
"""

from __future__ import annotations

import json
import logging
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from dicontrol.bus.zenoh_bus import BusOptions, open_session
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import FUZZ_MESSAGES
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import launched, progress
from dicontrol.fuzz.forge import FLAWS, KINDS, Forged, Forger, expected_refusals, kinds_for
from dicontrol.launch.process_memory import rss_mb
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import PartStats

TIP_BOUND_M = 1e-4  # the tip may not move more than this while the forged messages arrive [m]
SETTLE_S = 60.0  # how long the parts may take to count what was sent [s]


def _rejected(stats: Mapping[str, PartStats], client: Any) -> Counter[tuple[str, str]]:
    """Every part's refusals by (part, key), and the campaign's own client's (the plant's public keys)."""
    parts = Counter({(part, key): n for part, s in stats.items() for key, n in s.rejected.items()})
    return parts + Counter({("client", key): n for key, n in client.rejections.snapshot()["rejected"].items()})


def _field(stats: Mapping[str, PartStats], part: str, name: str, missing: Any = None) -> Any:
    """Field ``name`` of ``part``'s statistics, or ``missing`` when the part did not answer."""
    return getattr(stats[part], name) if part in stats else missing


def _send(session: zenoh.Session, messages: list[Forged], progress_every: int) -> float:
    """Put (or query) every message; return the seconds it took."""
    pubs: dict[str, Any] = {}
    start = time.monotonic()
    for i, m in enumerate(messages, 1):
        if m.kind == "set":
            replies = list(session.get(m.key, payload=m.payload, timeout=5.0))
            if not any(r.ok is not None for r in replies):
                raise DicError(f"the orchestrator did not answer forged set request {i}")
        else:
            pub = pubs.get(m.key)
            if pub is None:
                pub = pubs[m.key] = session.declare_publisher(m.key, congestion_control=zenoh.CongestionControl.BLOCK)
            if m.attachment is None:
                pub.put(m.payload)
            else:
                pub.put(m.payload, attachment=m.attachment)
        if i % progress_every == 0:
            progress(f"  fuzz: {i:,} of {len(messages):,} sent ({time.monotonic() - start:.0f} s)")
    for pub in pubs.values():
        pub.undeclare()
    return time.monotonic() - start


def run_fuzz(
    cfg: SystemConfig, out_dir: Path, messages: int = FUZZ_MESSAGES, seed: int | None = None
) -> dict[str, Any]:
    """Launch ``cfg``'s arm, send ``messages`` forged messages drawn from ``seed`` (default: the system's);
    the checks and the counts."""
    seed = cfg.seed if seed is None else seed
    if messages < 1:
        raise DicError(f"--messages must be at least 1, got {messages}")
    cfg = replace(cfg, duration_s=None)
    n = len(cfg.q0)
    forged = list(Forger(cfg.arm, n, seed).campaign(messages, kinds_for(cfg.pd_loop)))
    expected = expected_refusals(forged)
    sent = Counter((m.kind, m.flaw) for m in forged)
    keys = Keys(cfg.arm)
    parts = ["plant", "orchestrator", *[f"agent{i}" for i in range(n)]]
    with launched(cfg, out_dir, f"fuzz on {cfg.robot}, {messages:,} messages, seed {seed}") as h:
        assert h.system is not None
        client, run = h.client, h.run
        run.settle(np.zeros(len(run.task)), 1e-3, 1e-3, min_s=1.0)
        before = client.all_stats()
        before_refused = _rejected(before, client)
        missing = [p for p in parts if p not in before]
        if missing:
            raise DicError(f"no statistics from {missing} before the campaign")
        rss_before = {name: rss_mb(p.pid) for name, p in h.system.procs.items()}
        k0 = run.wait_pair(0)[0].k
        tip0 = np.array(client.pairs[-1][1].pos)
        progress(f"  fuzz: sending {messages:,} forged messages on {len({m.key for m in forged})} keys")
        session = open_session(BusOptions(connect=(h.system.endpoint,)))
        quiet = logging.getLogger("dic.rejections")  # this client refusing the forged state and ee is expected
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        try:
            send_s = _send(session, forged, max(1, messages // 10))
            progress(f"  fuzz: sent in {send_s:.1f} s; waiting for the parts to count them")
            deadline = time.monotonic() + SETTLE_S
            while True:
                run.check()
                after = client.all_stats()
                got = _rejected(after, client) - before_refused
                if all(got[pk] >= c for pk, c in expected.items()) or time.monotonic() > deadline:
                    break
                time.sleep(0.25)
            time.sleep(1.0)  # anything still arriving would count beyond what was expected
        finally:
            session.close()
            quiet.setLevel(level)
        after = client.all_stats()
        got = _rejected(after, client) - before_refused
        k1 = run.wait_pair(0)[0].k
        pairs = client.pairs_since(k0)
        tips = np.array([p[1].pos for p in pairs])
        rss_after = {name: rss_mb(p.pid) for name, p in h.system.procs.items()}
        alive = client.bus.alive(keys.alive("*"))
        exited = h.system.exited()
    mismatched = {
        f"{part} {key}": {"expected": expected[(part, key)], "counted": got[(part, key)]}
        for part, key in sorted(set(expected) | set(got))
        if expected[(part, key)] != got[(part, key)]
    }
    tip_moved = float(np.max(np.linalg.norm(tips - tip0, axis=1))) if len(tips) else 0.0
    wrenches = [p[0].wrench for p in pairs]
    checks = {
        "every part alive": not exited and all(keys.alive(p) in alive for p in parts),
        "every refusal counted, key by key": not mismatched,
        f"tip moved less than {TIP_BOUND_M * 1e3:g} mm": tip_moved < TIP_BOUND_M,
        "no wrench applied at any step": bool(wrenches) and not any(any(w) for w in wrenches),
        "the orchestrator still distributes rows": _field(after, "orchestrator", "distributions", 0)
        > _field(before, "orchestrator", "distributions", 0),
        "no dic set accepted": _field(after, "orchestrator", "set_count")
        == _field(before, "orchestrator", "set_count"),
        "decoupler unchanged": all(
            _field(after, f"agent{i}", "decoupler") == _field(before, f"agent{i}", "decoupler") for i in range(n)
        ),
    }
    result = {
        "robot": cfg.robot,
        "messages": messages,
        "seed": seed,
        "send_s": round(send_s, 2),
        "steps_during": k1 - k0,
        "tip_moved_m": tip_moved,
        "checks": checks,
        "passed": all(checks.values()),
        "pd_loop": cfg.pd_loop,
        "sent": {
            kind: {flaw: sent[(kind, flaw)] for flaw in FLAWS if sent[(kind, flaw)]}
            for kind in KINDS
            if any(sent[(kind, flaw)] for flaw in FLAWS)
        },
        "counted": {f"{part} {key}": got[(part, key)] for part, key in sorted(got)},
        "expected": {f"{part} {key}": c for (part, key), c in sorted(expected.items())},
        "mismatched": mismatched,
        "rss_mb": {name: {"before": rss_before.get(name), "after": rss_after.get(name)} for name in rss_before},
        "exited": exited,
        "last_reasons": {p: dict(s.last_reason) for p, s in after.items()},
    }
    (out_dir / "fuzz.json").write_text(json.dumps(result, indent=2, sort_keys=True))
    return result


def summary(result: dict[str, Any]) -> list[str]:
    """The campaign in a few lines: what was sent, the checks, the memory."""
    lines = [
        f"fuzz on {result['robot']}: {result['messages']:,} forged messages (seed {result['seed']}), "
        f"sent in {result['send_s']} s while the arm ran {result['steps_during']:,} steps"
    ]
    for kind, flaws in result["sent"].items():
        lines.append(f"  {kind:<7} " + ", ".join(f"{flaw} {c:,}" for flaw, c in flaws.items()))
    lines.append(
        f"  refusals counted: {sum(result['counted'].values()):,} "
        f"(expected {sum(result['expected'].values()):,}, on {len(result['expected'])} part-keys)"
    )
    for name, check in result["checks"].items():
        lines.append(f"  {'PASS' if check else 'FAIL'}  {name}")
    for pk, m in result["mismatched"].items():
        lines.append(f"        {pk}: expected {m['expected']:,}, counted {m['counted']:,}")
    lines.append(f"  tip moved {result['tip_moved_m'] * 1e6:.2f} um")
    mem = [
        f"{name} {v['before']:.0f}->{v['after']:.0f}"
        for name, v in result["rss_mb"].items()
        if v["before"] is not None and v["after"] is not None
    ]
    lines.append("  resident memory [MB]: " + ", ".join(mem))
    return lines
