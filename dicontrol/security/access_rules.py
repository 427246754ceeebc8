"""Who may write what: the router's access control, one role per part, every key with its writers only.

Roles: ``plant``, ``agent<i>``, ``orchestrator``, ``operator`` (a person's tools: wrenches and
``dic set``, and their ROS 2 nodes' wrenches and equilibrium poses to the bridge), ``viewer`` (read only) and
``ros2-bridge`` (the arm's ROS 2 topics; what ROS sends, put as the operator would). Each role's subject is
its user name and its certificate's common name together (both must match). Everything is denied unless allowed:

- every authenticated role may subscribe, watch liveliness, query the configuration, the statistics
  and the gain rows, and have messages delivered to it (egress);
- only the plant puts sensing, the plant's state and its contact; only agent i puts joint i's command, drive
  command, angles and external torque; only the orchestrator puts gain rows and the wrench estimate and serves
  the configuration, the rows and ``dic set``; only
  the operator puts wrenches and queries ``orchestrator/set``; each part serves its own statistics
  and declares its own liveliness token.

Rules are per arm: a profile made for arms A and B (``dic certs --arm A --arm B``) has each role once per arm,
``<role>@<arm>`` (its user name and its certificate's common name), and every rule of ``<role>@A`` names
``dic/A/...`` only: what one arm's credentials put, serve, ask, read or are delivered never is another arm's.
The ROS 2 samples and rmw_zenoh's tokens (``<domain>/**/<topic>/...``, ``@ros2_lv/**``) name no arm: they are
shared by every arm's operator and bridge on one router (docs/security.md). Zenoh's message kinds: put, delete,
declare_subscriber, query, declare_queryable, reply, liveliness_token, declare_liveliness_subscriber,
liveliness_query. Measured here (zenoh 1.10.2): a put needs ingress on the sender's link and egress on
the receiver's; a get needs query and reply both ways and declare_queryable; a publisher or querier
declared by a session also needs declare_subscriber and declare_queryable egress, or its puts vanish.
"""

from __future__ import annotations

from typing import Any

from dicontrol.protocol.ros2_topics import IN, LIVELINESS, OUT, bridge_node_name, node_tokens, sample_keys

BRIDGE = "ros2-bridge"
TOOL_ROLES = ("operator", "viewer", BRIDGE)  # roles of programs beside the arm's parts (not in its containers)
ROS_KEYS = [*sample_keys(IN), *sample_keys(OUT), LIVELINESS]  # the bridge's ROS 2 samples and tokens, any arm's


def identity(role: str, arm: str) -> str:
    """The user name and certificate common name of ``role`` on ``arm``: ``<role>@<arm>``; the router, shared by
    every arm, is ``router``."""
    return "router" if role == "router" else f"{role}@{arm}"


def everything(arm: str) -> list[str]:
    """Every key an authenticated role of ``arm`` may read and be delivered: the arm's, and the ROS 2 keys."""
    return [f"dic/{arm}/**", *ROS_KEYS]


def roles(joints: int) -> list[str]:
    """Every role of an arm with up to ``joints`` joints."""
    return ["router", "orchestrator", "plant", *[f"agent{i}" for i in range(joints)], "operator", "viewer", BRIDGE]


def _rule(rule_id: str, flows: list[str], messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": flows, "messages": messages, "key_exprs": keys}


def role_writes(role: str, arm: str) -> tuple[list[str], list[str], list[str]]:
    """What ``role`` of ``arm`` alone may (put, serve and reply on, query) beyond the common reads."""
    if role == "plant":
        return (
            [
                f"dic/{arm}/joint/*/sense",
                f"dic/{arm}/plant/state",
                f"dic/{arm}/plant/ee",
                f"dic/{arm}/plant/contact",
                f"dic/{arm}/plant/status",
                f"dic/{arm}/stats/plant/final",
                f"dic/{arm}/log/plant",
            ],
            [f"dic/{arm}/stats/plant"],
            [],
        )
    if role.startswith("agent"):
        return (
            [
                f"dic/{arm}/joint/{role[5:]}/cmd",
                f"dic/{arm}/joint/{role[5:]}/drive",
                f"dic/{arm}/joint/{role[5:]}/angle",
                f"dic/{arm}/joint/{role[5:]}/basis_angle",
                f"dic/{arm}/joint/{role[5:]}/external_torque",
                f"dic/{arm}/stats/{role}/final",
                f"dic/{arm}/log/{role}",
            ],
            [f"dic/{arm}/stats/{role}"],
            [],
        )
    if role == "orchestrator":
        return (
            [
                f"dic/{arm}/joint/*/gains",
                f"dic/{arm}/orchestrator/wrench_estimate",
                f"dic/{arm}/stats/orchestrator/final",
                f"dic/{arm}/log/orchestrator",
            ],
            [
                f"dic/{arm}/config",
                f"dic/{arm}/joint/*/gains",
                f"dic/{arm}/orchestrator/set",
                f"dic/{arm}/stats/orchestrator",
            ],
            [],
        )
    if role == "operator":  # and a person's ROS 2 nodes: the bridge's inputs; an experiment's step limit
        return (
            [f"dic/{arm}/plant/wrench", f"dic/{arm}/plant/step_limit", *sample_keys(IN)],
            [],
            [f"dic/{arm}/orchestrator/set"],
        )
    if role == BRIDGE:  # the arm's ROS 2 topics out; ROS's wrenches and equilibrium poses in, as the operator
        return (
            [f"dic/{arm}/plant/wrench", *sample_keys(OUT), f"dic/{arm}/log/ros2-bridge"],
            [],
            [f"dic/{arm}/orchestrator/set"],
        )
    return ([], [], [])


def access_control(arms: tuple[str, ...], joints: int) -> dict[str, Any]:
    """The router's ``access_control`` block for ``arms``, each of up to ``joints`` joints (deny by default)."""
    parts = [r for r in roles(joints) if r != "router"]
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for arm in arms:
        names = [identity(role, arm) for role in parts]
        keys = everything(arm)
        own_common = [f"deliver@{arm}", f"read@{arm}", f"ask@{arm}"]
        rules += [
            _rule(
                own_common[0],
                ["egress"],
                ["put", "reply", "query", "liveliness_token", "declare_subscriber", "declare_queryable"],
                keys,
            ),
            _rule(
                own_common[1],
                ["ingress"],
                ["declare_subscriber", "liveliness_query", "declare_liveliness_subscriber"],
                keys,
            ),
            _rule(
                own_common[2],
                ["ingress"],
                ["query"],
                [f"dic/{arm}/config", f"dic/{arm}/stats/**", f"dic/{arm}/joint/*/gains"],
            ),
        ]
        subjects.append({"id": f"authenticated@{arm}", "usernames": names, "cert_common_names": names})
        policies.append({"id": f"everyone@{arm}", "rules": own_common, "subjects": [f"authenticated@{arm}"]})
        for role in parts:
            name = identity(role, arm)
            puts, serves, queries = role_writes(role, arm)
            own = []
            if puts:
                rules.append(_rule(f"{name}-put", ["ingress"], ["put"], puts))
                own.append(f"{name}-put")
            if serves:
                rules.append(_rule(f"{name}-serve", ["ingress"], ["declare_queryable", "reply"], serves))
                own.append(f"{name}-serve")
            if queries:
                rules.append(_rule(f"{name}-query", ["ingress"], ["query"], queries))
                own.append(f"{name}-query")
            if role not in TOOL_ROLES:
                rules.append(_rule(f"{name}-alive", ["ingress"], ["liveliness_token"], [f"dic/{arm}/alive/{role}"]))
                own.append(f"{name}-alive")
            if role == BRIDGE:  # rmw_zenoh's tokens of its own node only: how ROS 2 tools find it and its topics
                rules.append(
                    _rule(f"{name}-ros-alive", ["ingress"], ["liveliness_token"], node_tokens(bridge_node_name(arm)))
                )
                own.append(f"{name}-ros-alive")
            if role == "operator":  # a person's ROS 2 nodes, of any name but a bridge's
                rules.append(_rule(f"{name}-ros-alive", ["ingress"], ["liveliness_token"], [LIVELINESS]))
                rules.append(
                    {
                        **_rule(
                            f"{name}-not-a-bridge",
                            ["ingress"],
                            ["liveliness_token"],
                            [k for a in arms for k in node_tokens(bridge_node_name(a))],
                        ),
                        "permission": "deny",
                    }
                )
                own += [f"{name}-ros-alive", f"{name}-not-a-bridge"]
            others = [f"dic/{b}/**" for b in arms if b != arm]
            if role in ("operator", BRIDGE) and others:  # the ROS topics' patterns (*/**/topic/type/*) match
                # dic/<b>/.../topic/type/x too: never another arm's keys
                rules.append({**_rule(f"{name}-no-other-arm", ["ingress"], ["put"], others), "permission": "deny"})
                own.append(f"{name}-no-other-arm")
            if own:
                subjects.append({"id": name, "usernames": [name], "cert_common_names": [name]})
                policies.append({"id": name, "rules": own, "subjects": [name]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
