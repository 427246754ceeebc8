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

Key expressions are written for any arm id (``dic/*/...``). Zenoh's message kinds: put, delete,
declare_subscriber, query, declare_queryable, reply, liveliness_token, declare_liveliness_subscriber,
liveliness_query. Measured here (zenoh 1.10.2): a put needs ingress on the sender's link and egress on
the receiver's; a get needs query and reply both ways and declare_queryable; a publisher or querier
declared by a session also needs declare_subscriber and declare_queryable egress, or its puts vanish.
"""

from __future__ import annotations

from typing import Any

from dicontrol.protocol.ros2_topics import IN, LIVELINESS, OUT, sample_keys

EVERYTHING = ["dic/**", "*/**", LIVELINESS]  # dic's keys, and the ROS 2 bridge's samples and tokens (read only)
BRIDGE = "ros2-bridge"
TOOL_ROLES = ("operator", "viewer", BRIDGE)  # roles of programs beside the arm's parts (not in its containers)


def roles(joints: int) -> list[str]:
    """Every role of an arm with up to ``joints`` joints."""
    return ["router", "orchestrator", "plant", *[f"agent{i}" for i in range(joints)], "operator", "viewer", BRIDGE]


def _rule(rule_id: str, flows: list[str], messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": flows, "messages": messages, "key_exprs": keys}


def role_writes(role: str) -> tuple[list[str], list[str], list[str]]:
    """What ``role`` alone may (put, serve and reply on, query) beyond the common reads."""
    if role == "plant":
        return (
            [
                "dic/*/joint/*/sense",
                "dic/*/plant/state",
                "dic/*/plant/ee",
                "dic/*/plant/contact",
                "dic/*/plant/status",
                "dic/*/stats/plant/final",
                "dic/*/log/plant",
            ],
            ["dic/*/stats/plant"],
            [],
        )
    if role.startswith("agent"):
        return (
            [
                f"dic/*/joint/{role[5:]}/cmd",
                f"dic/*/joint/{role[5:]}/drive",
                f"dic/*/joint/{role[5:]}/angle",
                f"dic/*/joint/{role[5:]}/basis_angle",
                f"dic/*/joint/{role[5:]}/external_torque",
                f"dic/*/stats/{role}/final",
                f"dic/*/log/{role}",
            ],
            [f"dic/*/stats/{role}"],
            [],
        )
    if role == "orchestrator":
        return (
            [
                "dic/*/joint/*/gains",
                "dic/*/orchestrator/wrench_estimate",
                "dic/*/stats/orchestrator/final",
                "dic/*/log/orchestrator",
            ],
            ["dic/*/config", "dic/*/joint/*/gains", "dic/*/orchestrator/set", "dic/*/stats/orchestrator"],
            [],
        )
    if role == "operator":  # and a person's ROS 2 nodes: the bridge's inputs; an experiment's step limit
        return (["dic/*/plant/wrench", "dic/*/plant/step_limit", *sample_keys(IN)], [], ["dic/*/orchestrator/set"])
    if role == BRIDGE:  # the arm's ROS 2 topics out; ROS's wrenches and equilibrium poses in, as the operator
        return (["dic/*/plant/wrench", *sample_keys(OUT), "dic/*/log/ros2-bridge"], [], ["dic/*/orchestrator/set"])
    return ([], [], [])


def access_control(joints: int) -> dict[str, Any]:
    """The router's ``access_control`` block for an arm of up to ``joints`` joints (deny by default)."""
    parts = [r for r in roles(joints) if r != "router"]
    rules = [
        _rule(
            "deliver",
            ["egress"],
            ["put", "reply", "query", "liveliness_token", "declare_subscriber", "declare_queryable"],
            EVERYTHING,
        ),
        _rule(
            "read", ["ingress"], ["declare_subscriber", "liveliness_query", "declare_liveliness_subscriber"], EVERYTHING
        ),
        _rule("ask", ["ingress"], ["query"], ["dic/*/config", "dic/*/stats/**", "dic/*/joint/*/gains"]),
    ]
    subjects: list[dict[str, Any]] = [{"id": "authenticated", "usernames": parts, "cert_common_names": parts}]
    policies: list[dict[str, Any]] = [
        {"id": "everyone", "rules": ["deliver", "read", "ask"], "subjects": ["authenticated"]}
    ]
    for role in parts:
        puts, serves, queries = role_writes(role)
        own = []
        if puts:
            rules.append(_rule(f"{role}-put", ["ingress"], ["put"], puts))
            own.append(f"{role}-put")
        if serves:
            rules.append(_rule(f"{role}-serve", ["ingress"], ["declare_queryable", "reply"], serves))
            own.append(f"{role}-serve")
        if queries:
            rules.append(_rule(f"{role}-query", ["ingress"], ["query"], queries))
            own.append(f"{role}-query")
        if role not in TOOL_ROLES:
            rules.append(_rule(f"{role}-alive", ["ingress"], ["liveliness_token"], [f"dic/*/alive/{role}"]))
            own.append(f"{role}-alive")
        if role in ("operator", BRIDGE):  # rmw_zenoh's tokens: how ROS 2 tools find a node and its topics
            rules.append(_rule(f"{role}-ros-alive", ["ingress"], ["liveliness_token"], [LIVELINESS]))
            own.append(f"{role}-ros-alive")
        if own:
            subjects.append({"id": role, "usernames": [role], "cert_common_names": [role]})
            policies.append({"id": role, "rules": own, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
