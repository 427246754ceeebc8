"""`dic certs`: everything the secure profile needs in one folder, made by one command.

DIR/ca.pem                  the certificate authority every part trusts (its key, ca.key, signs the others)
DIR/<role>.pem, <role>.key  each role's certificate (common name = role) and key
DIR/users.txt               user:password per role, read by the router only
DIR/<role>.json5            each part's Zenoh configuration: TLS with mutual authentication, its user name
                            and password; the router's also has the access rules (dicontrol/security/access_rules.py)

Start a part with ``--zenoh-config DIR/<role>.json5`` and ``tls/HOST:PORT`` endpoints; copy to each
host only ca.pem and that host's roles' files (users.txt and ca.key stay with the router).
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dicontrol.bus.zenoh_bus import RECONNECT
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import ROUTER_PORT
from dicontrol.security.access_rules import TOOL_ROLES, access_control, roles
from dicontrol.security.certificates import DEFAULT_HOSTS, make_ca, make_leaf, write_pem

MAX_JOINTS = 14  # the longest catalogue arm (chain14): one folder serves every robot


def router_endpoint(hosts: Sequence[str]) -> str:
    """Where the profile's router listens when `dic router` is given no --listen: TLS on the first of ``hosts``
    (loopback by default), at Zenoh's port."""
    host = hosts[0]
    return f"tls/[{host}]:{ROUTER_PORT}" if ":" in host else f"tls/{host}:{ROUTER_PORT}"


def role_config(out: Path, role: str, password: str | None, hosts: Sequence[str] = DEFAULT_HOSTS) -> dict[str, Any]:
    """The Zenoh configuration of ``role`` (paths absolute, so it may be used from any directory). Only the
    router's has listening keys: every other role connects to it and serves nothing (its certificate could
    not serve: it is valid for a TLS client only)."""
    d = out.resolve()
    tls = {
        "root_ca_certificate": str(d / "ca.pem"),
        "enable_mtls": True,
        "verify_name_on_connect": True,
        "connect_private_key": str(d / f"{role}.key"),
        "connect_certificate": str(d / f"{role}.pem"),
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
        conf["access_control"] = access_control(MAX_JOINTS)
    else:
        conf["transport"]["auth"]["usrpwd"] = {"user": role, "password": password}
    return conf


def make_profile(out: Path, hosts: Sequence[str] = DEFAULT_HOSTS, force: bool = False) -> list[str]:
    """Write the secure profile into ``out``; return the roles made. Refuses to overwrite one unless ``force``."""
    if (out / "ca.pem").exists() and not force:
        raise DicError(
            f"{out} already holds a secure profile (ca.pem); --force makes a new one, and every "
            "part must then be given the new files"
        )
    out.mkdir(parents=True, exist_ok=True)
    ca_key, ca_cert = make_ca()
    write_pem(out / "ca.key", ca_key)
    write_pem(out / "ca.pem", ca_cert)
    made = roles(MAX_JOINTS)
    passwords = {role: secrets.token_urlsafe(18) for role in made if role != "router"}
    for role in made:
        key, cert = make_leaf(ca_key, ca_cert, role, hosts, serves=role == "router")
        write_pem(out / f"{role}.key", key)
        write_pem(out / f"{role}.pem", cert)
    _write_private(out / "users.txt", "".join(f"{r}:{p}\n" for r, p in passwords.items()))
    for role in made:
        _write_private(out / f"{role}.json5", json.dumps(role_config(out, role, passwords.get(role), hosts), indent=2))
    return made


def role_files(out: Path, role: str) -> list[Path]:
    """The files a part of ``role`` needs, absolute: the CA's certificate, its own certificate, key and
    configuration, and for the router the users' dictionary (ca.key is needed by no part)."""
    d = out.resolve()
    files = [d / "ca.pem", d / f"{role}.pem", d / f"{role}.key", d / f"{role}.json5"]
    return files + [d / "users.txt"] if role == "router" else files


def give_to(out: Path, uid: int, gid: int) -> int:
    """Hand the parts' private files in the profile at ``out`` (their keys, their Zenoh configurations with
    the passwords, the router's users.txt) to ``uid``:``gid``, for containers whose parts run as that user.
    Certificates stay their owner's (they are readable by all, and a part must not be able to replace the
    CA's); so do ca.key and the tools' roles (operator, viewer, ros2-bridge). Every part then shares one uid: what keeps
    a container from another role's key is that only its own files are mounted into it. Returns how many
    files; DicError where not allowed."""
    parts = [r for r in roles(MAX_JOINTS) if r not in TOOL_ROLES]  # those are for the host's tools
    files = sorted({f for role in parts for f in role_files(out, role) if f.suffix != ".pem"})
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


def config_file(out: Path, role: str) -> Path:
    """The Zenoh configuration file of ``role`` in a profile folder; raises DicError if it is not there."""
    path = out / f"{role}.json5"
    if not path.is_file():
        raise DicError(f"{path} does not exist: make the secure profile with `dic certs --out {out}`")
    return path


def tls_endpoint(endpoint: str) -> str:
    """``tcp/HOST:PORT`` as ``tls/HOST:PORT`` (the secure profile listens and connects on TLS only)."""
    proto, sep, rest = endpoint.partition("/")
    if not sep or proto not in ("tcp", "tls"):
        raise DicError(f"endpoint {endpoint!r}: the secure profile needs tcp/HOST:PORT or tls/HOST:PORT")
    return f"tls/{rest}"
