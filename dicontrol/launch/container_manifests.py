"""The container files of one arm: a compose file and Kubernetes manifests, one container per part.

Every part runs from the one image (deploy/Containerfile), the part chosen by its command. Parts are
router clients and find the router by name (``router`` on the compose network, the ``dic-router``
Service in Kubernetes); the agents and the plant take everything else from the configuration the
orchestrator serves, and the orchestrator reads the arm's options from a mounted file (compose) or a
ConfigMap (Kubernetes). Pure functions from the arm's size to plain data, written as YAML by `dic manifests`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dicontrol.config.command_defaults import ROUTER_PORT

CONFIG_MOUNT = "/etc/dic"  # where the orchestrator finds system.yaml inside its container
SYSTEM_FILE = "system.yaml"
GENERATED = (
    "# Made by `dic manifests --config {config} --out {out}`; change {config} and run it again\n"
    "# (tests/launch/test_container_manifests.py checks that the files here are current).\n"
)


def part_commands(joints: int, scheme: str = "tcp") -> list[tuple[str, list[str]]]:
    """Each part's name and its `dic` arguments, router first (listening on ``scheme``, tcp or tls) and
    agent i as ``agent<i>``."""
    parts = [
        ("router", ["router", "--listen", f"{scheme}/0.0.0.0:{ROUTER_PORT}"]),
        ("orchestrator", ["orchestrator", "--config", f"{CONFIG_MOUNT}/{SYSTEM_FILE}"]),
        ("plant", ["plant"]),
    ]
    return parts + [(f"agent{i}", ["agent", "--joint", str(i)]) for i in range(joints)]


def compose_file(
    joints: int,
    image: str,
    port: int = ROUTER_PORT,
    address: str = "127.0.0.1",
    secure: dict[str, list[Path]] | None = None,
    arm_files: tuple[str, ...] = (),
) -> dict[str, Any]:
    """A compose file (compose specification; podman-compose and docker compose) for an arm of ``joints``
    joints: a service per part, each in its own container on the project's network, the router's port
    published on the host's ``address``:``port`` for tools (loopback by default: without the secure
    profile anyone who reaches the router can move a joint), the options file mounted into the orchestrator.

    With ``secure`` (role -> its files, absolute: dicontrol.security.profile.role_files) every link is TLS: each
    part's own files are mounted read-only at the same path, its Zenoh configuration named by
    DIC_ZENOH_CONFIG, the router listening with the access rules.

    ``arm_files``: an imported arm's settings file and model, paths relative to the options file's folder
    as its ``robot:`` names them; mounted into the orchestrator, which runs in CONFIG_MOUNT and serves
    them to the other parts with the configuration."""
    services: dict[str, Any] = {}
    previous: str | None = None
    scheme = "tcp" if secure is None else "tls"
    for name, args in part_commands(joints, scheme):
        service: dict[str, Any] = {"image": image, "command": args, "restart": "on-failure"}
        environment: dict[str, str] = {}
        volumes: list[str] = []
        if name == "router":
            service["ports"] = [f"{address}:{port}:{ROUTER_PORT}"]
        else:
            environment["DIC_CONNECT"] = f"{scheme}/router:{ROUTER_PORT}"
            service["depends_on"] = [previous]
        if secure is not None:
            environment["DIC_ZENOH_CONFIG"] = str(next(f for f in secure[name] if f.suffix == ".json5"))
            volumes += [f"{f}:{f}:ro" for f in secure[name]]
        if environment:
            service["environment"] = environment
        if name == "orchestrator":
            volumes[:0] = [f"./{SYSTEM_FILE}:{CONFIG_MOUNT}/{SYSTEM_FILE}:ro"] + [
                f"./{f}:{CONFIG_MOUNT}/{f}:ro" for f in arm_files
            ]
            if arm_files:
                service["working_dir"] = CONFIG_MOUNT
        if volumes:
            service["volumes"] = volumes
        services[name] = service
        previous = name if name in ("router", "orchestrator") else previous
    return {"services": services}


def kube_config_map(
    system_text: str, router_host: str = "dic-router", arm_texts: tuple[str, ...] = ()
) -> dict[str, Any]:
    """The ConfigMap ``dic-system``: the arm's options file, the endpoint every part connects to, and an
    imported arm's settings and model texts (``arm-file-0``, ``arm-file-1``)."""
    data = {"connect": f"tcp/{router_host}:{ROUTER_PORT}", SYSTEM_FILE: system_text}
    data |= {f"arm-file-{i}": text for i, text in enumerate(arm_texts)}
    return {
        "apiVersion": "v1",
        "kind": "ConfigMap",
        "metadata": {"name": "dic-system", "labels": _labels("config")},
        "data": data,
    }


def kube_workloads(
    joints: int, image: str, port: int = ROUTER_PORT, address: str = "127.0.0.1", arm_files: tuple[str, ...] = ()
) -> list[dict[str, Any]]:
    """One Deployment per part (one replica, updated by Recreate: a new agent of a joint is not started
    beside the old one during a rollout), then the Service ``dic-router`` in front of the router. Agents
    prefer nodes without another agent (the paper's one computer per joint); the router's port is also
    bound on its node's ``address``:``port`` for tools there."""
    docs = []
    for name, args in part_commands(joints):
        role = "agent" if name.startswith("agent") else name
        container: dict[str, Any] = {"name": name, "image": image, "imagePullPolicy": "IfNotPresent", "args": args}
        pod: dict[str, Any] = {"containers": [container], "restartPolicy": "Always"}
        if name == "router":
            container["ports"] = [
                {"containerPort": ROUTER_PORT, "hostPort": port, "hostIP": address, "protocol": "TCP"}
            ]
        else:
            container["env"] = [
                {"name": "DIC_CONNECT", "valueFrom": {"configMapKeyRef": {"name": "dic-system", "key": "connect"}}}
            ]
        if name == "orchestrator":
            container["volumeMounts"] = [{"name": "system", "mountPath": CONFIG_MOUNT, "readOnly": True}]
            items = [{"key": SYSTEM_FILE, "path": SYSTEM_FILE}] + [
                {"key": f"arm-file-{i}", "path": f} for i, f in enumerate(arm_files)
            ]
            pod["volumes"] = [{"name": "system", "configMap": {"name": "dic-system", "items": items}}]
            if arm_files:
                container["workingDir"] = CONFIG_MOUNT
        if role == "agent":
            pod["affinity"] = {
                "podAntiAffinity": {
                    "preferredDuringSchedulingIgnoredDuringExecution": [
                        {
                            "weight": 100,
                            "podAffinityTerm": {
                                "topologyKey": "kubernetes.io/hostname",
                                "labelSelector": {"matchLabels": {"dic/role": "agent"}},
                            },
                        }
                    ]
                }
            }
        labels = _labels(role) | {"dic/part": name}
        docs.append(
            {
                "apiVersion": "apps/v1",
                "kind": "Deployment",
                "metadata": {"name": f"dic-{name}", "labels": labels},
                "spec": {
                    "replicas": 1,
                    "strategy": {"type": "Recreate"},
                    "selector": {"matchLabels": {"dic/part": name}},
                    "template": {"metadata": {"labels": labels}, "spec": pod},
                },
            }
        )
    docs.append(
        {
            "apiVersion": "v1",
            "kind": "Service",
            "metadata": {"name": "dic-router", "labels": _labels("router")},
            "spec": {
                "selector": {"dic/part": "router"},
                "ports": [{"name": "zenoh", "port": ROUTER_PORT, "targetPort": ROUTER_PORT, "protocol": "TCP"}],
            },
        }
    )
    return docs


def _labels(role: str) -> dict[str, str]:
    return {"app.kubernetes.io/name": "dic", "dic/role": role}
