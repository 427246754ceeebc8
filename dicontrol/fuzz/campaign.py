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

With ``secure`` the arm runs under the secure profile (one made for it in ``out/certs``) and every forged
message is sent once under each of the arm's roles' credentials (every part's, the operator's, the viewer's,
the ROS 2 bridge's). The router lets through only the messages of the role that owns their key (its access
rules, dicontrol/security/access_rules.py), so the parts must count exactly the refusals of the owners' sends:
one more would be a stranger's message that reached a part. A `dic set` asked by a role that may not ask it
must go unanswered. Then the viewer sends one query of every part's statistics carrying OVERSIZED_QUERY_BYTES,
and a second orchestrator and a second plant are started with their roles' own files: both must be refused
(exit 2), and the arm must go on as before.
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
from dicontrol.security.access_rules import role_writes, roles
from dicontrol.security.profile import config_file

OVERSIZED_QUERY_BYTES = 100_000_000  # the viewer's query of every part's statistics, with --secure [bytes]
ASK_GRACE_S = 1.5  # how long a stranger's `dic set` request is given to be answered, which it must not be [s]
TIP_BOUND_M = 1e-4  # the tip may not move more than this while the forged messages arrive [m]
SETTLE_S = 60.0  # how long the parts may take to count what was sent [s]


def _rejected(stats: Mapping[str, PartStats], client: Any) -> Counter[tuple[str, str]]:
    """Every part's refusals by (part, key), and the campaign's own client's (the plant's public keys)."""
    parts = Counter({(part, key): n for part, s in stats.items() for key, n in s.rejected.items()})
    return parts + Counter({("client", key): n for key, n in client.rejections.snapshot()["rejected"].items()})


def _field(stats: Mapping[str, PartStats], part: str, name: str, missing: Any = None) -> Any:
    """Field ``name`` of ``part``'s statistics, or ``missing`` when the part did not answer."""
    return getattr(stats[part], name) if part in stats else missing


def _send(
    session: zenoh.Session, messages: list[Forged], progress_every: int, may_ask: bool = True
) -> tuple[float, list[int]]:
    """Put (or query) every message; return the seconds it took and the count of ``set`` queries answered (a
    one-element list that late answers still add to while the session is open).

    ``may_ask``: the session's role may ask `dic set`, so every forged request must be answered (refused); a role
    that may not ask sends its queries without waiting, and their answers, which must not come, are counted as
    they come: the caller keeps the session open past the queries' timeout (ASK_GRACE_S) before reading.
    """
    pubs: dict[str, Any] = {}
    start = time.monotonic()
    answered = [0]

    def count(reply: Any) -> None:
        answered[0] += reply.ok is not None

    for i, m in enumerate(messages, 1):
        if m.kind == "set":
            if may_ask:
                replies = list(session.get(m.key, payload=m.payload, timeout=5.0))
                if not any(r.ok is not None for r in replies):
                    raise DicError(f"the orchestrator did not answer forged set request {i}")
                answered[0] += 1
            else:
                session.get(m.key, count, payload=m.payload, timeout=ASK_GRACE_S / 2)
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
    return time.monotonic() - start, answered


def fuzz_roles(joints: int) -> list[str]:
    """The roles a secure campaign sends under: every part's of an arm of ``joints`` joints, and the tools'."""
    return [r for r in roles(joints) if r != "router"]


def owners(message: Forged, arm: str, roles: list[str]) -> tuple[str, ...]:
    """The roles among ``roles`` whose access rules let ``message`` through the router: those that may put its key,
    or, for a ``set`` request, ask it."""
    key = zenoh.KeyExpr(message.key)
    allowed = []
    for role in roles:
        puts, _, queries = role_writes(role, arm)
        if any(zenoh.KeyExpr(e).includes(key) for e in (queries if message.kind == "set" else puts)):
            allowed.append(role)
    return tuple(allowed)


def run_fuzz(
    cfg: SystemConfig, out_dir: Path, messages: int = FUZZ_MESSAGES, seed: int | None = None, secure: bool = False
) -> dict[str, Any]:
    """Launch ``cfg``'s arm, send ``messages`` forged messages drawn from ``seed`` (default: the system's);
    the checks and the counts. ``secure``: under the secure profile, the messages sent once per role (see the
    module's docstring)."""
    seed = cfg.seed if seed is None else seed
    if messages < 1:
        raise DicError(f"--messages must be at least 1, got {messages}")
    cfg = replace(cfg, duration_s=None)
    n = len(cfg.q0)
    forged = list(Forger(cfg.arm, n, seed).campaign(messages, kinds_for(cfg.pd_loop)))
    keys = Keys(cfg.arm)
    parts = ["plant", "orchestrator", *[f"agent{i}" for i in range(n)]]
    certs = None
    roles: list[str | None] = [None]  # None: the insecure profile's one anonymous client
    if secure:
        from dicontrol.security.profile import make_profile

        certs = out_dir / "certs"
        make_profile(certs, force=True, arms=(cfg.arm,))
        roles = list(fuzz_roles(n))
    role_names = [r for r in roles if r is not None]
    owned = {r: forged if r is None else [m for m in forged if r in owners(m, cfg.arm, role_names)] for r in roles}
    expected: Counter[tuple[str, str]] = Counter()
    for r in roles:
        expected += expected_refusals(owned[r])
    sent = Counter((m.kind, m.flaw) for m in forged)
    title = f"fuzz on {cfg.robot}, {messages:,} messages, seed {seed}" + (
        f", under each of {len(roles)} roles" if secure else ""
    )
    by_role: dict[str, dict[str, int]] = {}
    dup_codes: dict[str, int] = {}
    oversized_answers: int | None = None
    # not paced: the arm runs free while the forged messages arrive, as an arm in use would
    with launched(cfg, out_dir, title, paced=False, secure=certs) as h:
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
        quiet = logging.getLogger("dic.rejections")  # this client refusing the forged state and ee is expected
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        send_s = 0.0
        sessions: list[zenoh.Session] = []
        answers: dict[str, list[int]] = {}
        try:
            for role in roles:
                config = None if role is None or certs is None else config_file(certs, cfg.arm, role)
                session = open_session(BusOptions(connect=(h.system.endpoint,), config_file=config))
                sessions.append(session)  # open until the strangers' queries have had their time to be answered
                may_ask = role is None or any(m.kind == "set" for m in owned[role])
                took, answers[str(role)] = _send(session, forged, max(1, messages // 10), may_ask)
                send_s += took
                if role is not None:
                    by_role[role] = {"owned": len(owned[role]), "may_ask": may_ask, "set_answered": 0}
                    progress(f"  fuzz: as {role}: {len(owned[role]):,} of its messages on keys it owns ({took:.1f} s)")
            if any(not v["may_ask"] for v in by_role.values()):
                time.sleep(ASK_GRACE_S)  # past the strangers' queries' timeout: an answer would have come by now
            for role in by_role:
                by_role[role]["set_answered"] = answers[role][0]
            for session in sessions:
                session.close()
            sessions.clear()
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
            if certs is not None:
                oversized_answers, dup_codes = _secure_extras(cfg, h.system.endpoint, certs)
        finally:
            for session in sessions:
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
        "the arm kept stepping while the messages arrived": k1 > k0,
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
    if secure:
        checks["no dic set asked by a role that may not ask it was answered"] = not any(
            v["set_answered"] for v in by_role.values() if not v["may_ask"]
        )
        checks[f"the viewer's {OVERSIZED_QUERY_BYTES / 1e6:g} MB query lost no part"] = oversized_answers is not None
        checks["a second orchestrator and a second plant refused (exit 2)"] = dup_codes == {
            "orchestrator": 2,
            "plant": 2,
        }
    from dicontrol.cluster.code_version import commit

    result = {
        "robot": cfg.robot,
        "commit": commit(),
        "messages": messages,
        "seed": seed,
        "send_s": round(send_s, 2),
        "steps_during": k1 - k0,
        "tip_moved_m": tip_moved,
        "checks": checks,
        "passed": all(checks.values()),
        "pd_loop": cfg.pd_loop,
        "secure": secure,
        "roles": by_role,
        "oversized_query_answers": oversized_answers,
        "duplicate_exit_codes": dup_codes,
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


def _secure_extras(cfg: SystemConfig, endpoint: str, certs: Path) -> tuple[int | None, dict[str, int]]:
    """The viewer's oversized query (how many parts answered it, or None where a part was lost after it), and
    the exit codes of a second orchestrator and a second plant started with their roles' own files."""
    import os
    import subprocess
    import sys

    from dicontrol.launch.import_path import with_import_path

    keys = Keys(cfg.arm)
    viewer = open_session(BusOptions(connect=(endpoint,), config_file=config_file(certs, cfg.arm, "viewer")))
    try:
        progress(f"  fuzz: the viewer asks every part's statistics with {OVERSIZED_QUERY_BYTES / 1e6:g} MB")
        list(viewer.get(keys.stats_all, payload=b"x" * OVERSIZED_QUERY_BYTES, timeout=2.0))
        time.sleep(1.0)
        answers = len([r for r in viewer.get(keys.stats_all, payload=b"small", timeout=2.0) if r.ok is not None])
    finally:
        viewer.close()
    codes = {}
    for role in ("orchestrator", "plant"):
        argv = [sys.executable, "-m", "dicontrol.cli.main", role, "--connect", endpoint, "--arm", cfg.arm]
        argv += ["--zenoh-config", str(config_file(certs, cfg.arm, role))]
        if role == "orchestrator":
            argv += ["--robot", cfg.robot]
        progress(f"  fuzz: a second {role}, with its role's own files")
        res = subprocess.run(argv, capture_output=True, text=True, timeout=60, env=with_import_path(dict(os.environ)))
        codes[role] = res.returncode
    parts = 2 + len(cfg.q0)  # the plant, the orchestrator and an agent per joint: every part serving its statistics
    return (answers if answers == parts else None), codes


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
    for role, v in (result.get("roles") or {}).items():
        lines.append(f"  as {role}: {v['owned']:,} on its own keys; set requests answered {v['set_answered']}")
    return lines
