"""docs/security.md's rendered block: what each role of the secure profile may do, from the router's access rules
themselves (dicontrol/security/access_rules.py), so that the page cannot say other than the rules do."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dicontrol.protocol.ros2_topics import bridge_node_name
from dicontrol.security.access_rules import BRIDGE, TOOL_ROLES, role_writes

ARM = "ARM"  # the arm the table's role is of


def _keys(exprs: list[str]) -> str:
    """Key expressions without the ``dic/ARM/`` every one of them starts with, as code; the ROS 2 topics summed
    up."""
    dic = [f"`{e.removeprefix(f'dic/{ARM}/')}`" for e in exprs if e.startswith(f"dic/{ARM}/")]
    ros = [e for e in exprs if not e.startswith(f"dic/{ARM}/")]
    return ", ".join(dic + ([f"{len(ros)} ROS 2 topic(s)"] if ros else [])) or "-"


def role_rights_table(root: Path) -> str:
    """One row per role (agent i stands for every agent): what it alone may put, serve and ask, beyond what every
    authenticated role may (subscribe, watch liveliness, query the configuration, the statistics and the rows)."""
    lines = [
        "| role | puts (alone) | serves (alone) | queries (alone) | its liveliness token |",
        "| --- | --- | --- | --- | --- |",
    ]
    for role in ("plant", "agent0", "orchestrator", "operator", BRIDGE, "viewer"):
        puts, serves, queries = role_writes(role, ARM)
        name = "agent i (here 0)" if role == "agent0" else role
        token = "-" if role in TOOL_ROLES else f"`alive/{role}`"
        if role == BRIDGE:
            token = f"its own ROS 2 node's tokens (`{bridge_node_name(ARM)}`)"
        if role == "operator":
            token = "ROS 2 nodes' tokens, of any node but a bridge's"
        lines.append(f"| {name} | {_keys(puts)} | {_keys(serves)} | {_keys(queries)} | {token} |")
    return "\n".join(
        [
            *lines,
            "",
            "*Rendered from `dicontrol/security/access_rules.py`, the rules the router enforces, for the role "
            "`<role>@ARM`: every key is under `dic/ARM/`, its own arm's, and the same role of another arm of the "
            "profile has the same rights on its own arm only. Anything not listed is denied.*",
        ]
    )


BLOCKS: dict[str, Callable[[Path], str]] = {"role-rights-table": role_rights_table}
