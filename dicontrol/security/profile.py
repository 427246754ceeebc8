"""`dic certs`: everything the secure profile needs in one folder, made by one command.

DIR/ca.pem                       the certificate authority every part trusts (its key, ca.key, signs the others)
DIR/router.pem, .key, .json5     the router's certificate, key and Zenoh configuration, with the access rules
                                 (dicontrol/security/access_rules.py) of every arm of the profile
DIR/users.txt                    user:password per role and arm, read by the router only
DIR/<arm>/<role>.pem, .key       each role's certificate (common name ``<role>@<arm>``) and key, per arm
DIR/<arm>/<role>.json5           its Zenoh configuration: TLS with mutual authentication, its user name
                                 (``<role>@<arm>``) and password

One router serves every arm of its profile (``dic certs --arm left --arm right``); one arm's files move no
other arm. Start a part with ``--zenoh-config DIR/<arm>/<role>.json5`` and ``tls/HOST:PORT`` endpoints; copy to
each host only ca.pem and that host's roles' files (users.txt and ca.key stay with the router).
"""

from __future__ import annotations

import json
import os
import re
import secrets
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dicontrol.bus.zenoh_bus import MESSAGE_CAP, RECONNECT
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import ROUTER_PORT
from dicontrol.model.chain_model import MAX_JOINTS  # the longest arm, a chain: one folder serves every robot
from dicontrol.protocol.keys import DEFAULT_ARM
from dicontrol.protocol.ros2_topics import bridge_node_name
from dicontrol.security.access_rules import TOOL_ROLES, access_control, identity, roles
from dicontrol.security.certificates import DEFAULT_HOSTS, make_ca, make_leaf, write_pem

ARM_ID = re.compile(r"[A-Za-z0-9_-]+")  # an arm id a profile takes: a key chunk, a user name and a folder name


def role_dir(out: Path, arm: str, role: str) -> Path:
    """The folder of ``role``'s files on ``arm`` in the profile at ``out``: the router's at the top, the others'
    in the arm's folder."""
    return out if role == "router" else out / arm


def profile_arms(out: Path) -> tuple[str, ...]:
    """The arms the profile at ``out`` has credentials for (its arm folders), sorted."""
    return tuple(sorted(d.name for d in out.iterdir() if (d / "orchestrator.json5").is_file())) if out.is_dir() else ()


def router_endpoint(hosts: Sequence[str]) -> str:
    """Where the profile's router listens when `dic router` is given no --listen: TLS on the first of ``hosts``
    (loopback by default), at Zenoh's port."""
    host = hosts[0]
    return f"tls/[{host}]:{ROUTER_PORT}" if ":" in host else f"tls/{host}:{ROUTER_PORT}"


def role_config(
    out: Path, role: str, arm: str, password: str | None, arms: Sequence[str], hosts: Sequence[str] = DEFAULT_HOSTS
) -> dict[str, Any]:
    """The Zenoh configuration of ``role`` on ``arm`` (paths absolute, so it may be used from any directory). Only
    the router's has listening keys: every other role connects to it and serves nothing (its certificate could
    not serve: it is valid for a TLS client only). The router's carries the access rules of ``arms``."""
    d = out.resolve()
    own = role_dir(d, arm, role)
    tls = {
        "root_ca_certificate": str(d / "ca.pem"),
        "enable_mtls": True,
        "verify_name_on_connect": True,
        "connect_private_key": str(own / f"{role}.key"),
        "connect_certificate": str(own / f"{role}.pem"),
    }
    if role == "router":
        tls.update(listen_private_key=str(d / f"{role}.key"), listen_certificate=str(d / f"{role}.pem"))
    # Reconnection as fast as without a configuration file (dicontrol.bus.zenoh_bus.RECONNECT).
    conf: dict[str, Any] = {
        "transport": {"link": {"tls": tls}, "auth": {"usrpwd": {}}},
        "connect": {"retry": dict(RECONNECT)},
    }
    # Never Zenoh's default listener (plain TCP on every interface): the router on TLS at its host; a part,
    # even one started by hand as a peer, listens nowhere (its links would bypass the router's rules).
    conf["listen"] = {"endpoints": [router_endpoint(hosts)] if role == "router" else []}
    if role == "router":
        conf["transport"]["auth"]["usrpwd"] = {"dictionary_file": str(d / "users.txt")}
        conf["access_control"] = access_control(tuple(arms), MAX_JOINTS)
    else:
        conf["transport"]["auth"]["usrpwd"] = {"user": identity(role, arm), "password": password}
    for key, value in MESSAGE_CAP.items():  # the message size cap, for a zenohd started with this file too
        *path, leaf = key.split("/")
        node = conf
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value
    return conf


def make_profile(
    out: Path, hosts: Sequence[str] = DEFAULT_HOSTS, force: bool = False, arms: Sequence[str] = (DEFAULT_ARM,)
) -> list[str]:
    """Write the secure profile for ``arms`` into ``out``; return the roles made (each once per arm). Refuses
    to overwrite one unless ``force``, and an arm id that is not letters, digits, '_' and '-'."""
    arms = tuple(dict.fromkeys(arms))
    bad = [a for a in arms if not ARM_ID.fullmatch(a)]
    if bad or not arms:
        raise DicError(
            f"dic certs: arm id {bad[0]!r} must be letters, digits, '_' and '-' only (it names keys, users and a "
            "folder)"
            if bad
            else "dic certs: a profile needs at least one arm"
        )
    nodes: dict[str, str] = {}
    for a in arms:  # the bridges' ROS node names (their token rules) must differ too
        other = nodes.setdefault(bridge_node_name(a), a)
        if other != a:
            raise DicError(
                f"dic certs: arms {other!r} and {a!r} would have the same ROS 2 bridge node, {bridge_node_name(a)}"
            )
    if (out / "ca.pem").exists() and not force:
        raise DicError(
            f"{out} already holds a secure profile (ca.pem); --force makes a new one, and every "
            "part must then be given the new files"
        )
    out.mkdir(parents=True, exist_ok=True)
    if force:  # the arm folders of the profile replaced: their files would not be trusted by the new CA
        for old in profile_arms(out):
            for f in (out / old).iterdir():
                if f.suffix in (".pem", ".key", ".json5"):
                    f.unlink()
    ca_key, ca_cert = make_ca()
    write_pem(out / "ca.key", ca_key)
    write_pem(out / "ca.pem", ca_cert)
    parts = [r for r in roles(MAX_JOINTS) if r != "router"]
    made = [("router", arms[0]), *[(role, arm) for arm in arms for role in parts]]
    passwords = {identity(role, arm): secrets.token_urlsafe(18) for role, arm in made if role != "router"}
    for role, arm in made:
        folder = role_dir(out, arm, role)
        folder.mkdir(exist_ok=True)
        key, cert = make_leaf(ca_key, ca_cert, identity(role, arm), hosts, serves=role == "router")
        write_pem(folder / f"{role}.key", key)
        write_pem(folder / f"{role}.pem", cert)
    _write_private(out / "users.txt", "".join(f"{r}:{p}\n" for r, p in passwords.items()))
    for role, arm in made:
        conf = role_config(out, role, arm, passwords.get(identity(role, arm)), arms, hosts)
        _write_private(role_dir(out, arm, role) / f"{role}.json5", json.dumps(conf, indent=2))
    return [identity(role, arm) for role, arm in made]


def role_files(out: Path, arm: str, role: str) -> list[Path]:
    """The files a part of ``role`` on ``arm`` needs, absolute: the CA's certificate, its own certificate, key
    and configuration, and for the router the users' dictionary (ca.key is needed by no part)."""
    d = out.resolve()
    own = role_dir(d, arm, role)
    files = [d / "ca.pem", own / f"{role}.pem", own / f"{role}.key", own / f"{role}.json5"]
    return files + [d / "users.txt"] if role == "router" else files


def give_to(out: Path, uid: int, gid: int) -> int:
    """Hand the parts' private files in the profile at ``out`` (their keys, their Zenoh configurations with
    the passwords, the router's users.txt) to ``uid``:``gid``, for containers whose parts run as that user.
    Certificates stay their owner's (they are readable by all, and a part must not be able to replace the
    CA's); so do ca.key and the tools' roles (operator, viewer, ros2-bridge). Every part then shares one uid: what keeps
    a container from another role's key is that only its own files are mounted into it. Returns how many
    files; DicError where not allowed."""
    parts = [r for r in roles(MAX_JOINTS) if r not in TOOL_ROLES]  # those are for the host's tools
    files = sorted(
        {f for arm in profile_arms(out) for role in parts for f in role_files(out, arm, role) if f.suffix != ".pem"}
    )
    try:
        for f in files:
            os.chown(f, uid, gid, follow_symlinks=False)
    except PermissionError:
        raise DicError(
            f"cannot hand the profile's files to {uid}:{gid}: changing a file's owner needs root "
            "(or the files made by that user)"
        ) from None
    except FileNotFoundError as exc:
        raise DicError(f"{exc.filename} is missing: make the profile with `dic certs --out {out}`") from None
    return len(files)


def _write_private(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)  # before writing: a file that was there may have been readable by others
    with os.fdopen(fd, "w") as f:
        f.write(text)


def config_file(out: Path, arm: str, role: str) -> Path:
    """The Zenoh configuration file of ``role`` on ``arm`` in a profile folder; raises DicError, naming the arms
    the profile has, if it is not there."""
    path = role_dir(out, arm, role) / f"{role}.json5"
    if not path.is_file():
        arms = profile_arms(out)
        if not (out / "ca.pem").is_file():
            raise DicError(f"{out} holds no secure profile: make one with `dic certs --out {out} --arm {arm}`")
        raise DicError(
            f"{path} does not exist: the secure profile in {out} has "
            + (
                f"the arms {', '.join(arms)} only"
                if arms
                else "no arm folders (it was made before profiles were per arm)"
            )
            + f"; make one with `dic certs --out {out} --force"
            + "".join(f" --arm {a}" for a in dict.fromkeys((*arms, arm)))
            + "`"
        )
    return path


def tls_endpoint(endpoint: str) -> str:
    """``tcp/HOST:PORT`` as ``tls/HOST:PORT`` (the secure profile listens and connects on TLS only)."""
    proto, sep, rest = endpoint.partition("/")
    if not sep or proto not in ("tcp", "tls"):
        raise DicError(f"endpoint {endpoint!r}: the secure profile needs tcp/HOST:PORT or tls/HOST:PORT")
    return f"tls/{rest}"
