"""`dic manifests`'s work: the compose file and Kubernetes manifests of one arm written from its options file
(the command line reads the file and prints; what is checked and written is here)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dicontrol.common.errors import DicError
from dicontrol.protocol.keys import DEFAULT_ARM


@dataclass(frozen=True)
class ManifestRequest:
    """What `dic manifests` was asked for.

    Attributes:
        config: The options file (its folder is where the orchestrator's container runs).
        robot: The robot it names, as it names it.
        joints: The arm's joints (one agent container each).
        out: The folder the files go into.
        image: The container image every part runs.
        port: The router's TCP port (1..65535).
        address: The address the router's port is published on.
        secure: A secure profile's folder (`dic certs`), or None for the plain profile.
        arm: The arm id the options file runs (the profile's files of that arm are mounted).
    """

    config: Path
    robot: str
    joints: int
    out: Path
    image: str
    port: int
    address: str
    secure: Path | None = None
    arm: str = DEFAULT_ARM


@dataclass(frozen=True)
class ManifestsWritten:
    """The files written, in order, and how to start the arm from them."""

    files: tuple[Path, ...]
    how_to_start: str


def _manifest_dumper() -> type:
    """A YAML dumper for files people read: no anchors, multi-line text as a block, short lists on one line."""
    import yaml

    class Dumper(yaml.SafeDumper):
        def ignore_aliases(self, data: object) -> bool:
            return True

    def text(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
        return dumper.represent_scalar("tag:yaml.org,2002:str", value, style="|" if "\n" in value else None)

    def sequence(dumper: yaml.SafeDumper, value: list[object]) -> yaml.Node:
        flat = all(isinstance(v, str | int | float) for v in value)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flat)

    Dumper.add_representer(str, text)
    Dumper.add_representer(list, sequence)
    return Dumper


MANIFEST_DUMPER = _manifest_dumper()


def check_router_name(path: Path) -> None:
    """The parts reach the router as ``router`` (the compose service) and check its certificate's names."""
    from cryptography import x509

    cert = x509.load_pem_x509_certificate(path.read_bytes())
    try:
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        names = None
    if names is None or "router" not in names.get_values_for_type(x509.DNSName):
        raise DicError(
            f"{path} is not valid for the name router, which the containers reach it by: make the "
            f"profile with `dic certs --host router --host 127.0.0.1 ...`"
        )


def arm_files_of(config: Path, robot: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """An imported arm's settings file and model (paths as the options file names them, relative to its
    folder, which the orchestrator's container runs in) and their texts; () for a catalogue arm."""
    from dicontrol.model.arm_file import is_arm_file, served_files

    if not is_arm_file(robot):
        return (), ()
    rel = Path(robot)
    if rel.is_absolute() or ".." in rel.parts:
        raise DicError(
            f"{config}: robot {robot} must be a path below the options file's folder (the containers "
            f"mount it there), not an absolute one or one with '..'"
        )
    where = config.parent / rel
    copy = served_files(str(where))
    if copy is None:
        raise DicError(
            f"{where}: an arm whose model is one file beside its settings file (as `dic import-model` "
            f"writes it) can go into the containers; this one's model has includes or assets"
        )
    model = rel.parent / copy["model"]["name"]
    return (rel.as_posix(), model.as_posix()), (copy["settings"]["text"], copy["model"]["text"])


def write_manifests(req: ManifestRequest) -> ManifestsWritten:
    """Check ``req`` (the port, an imported arm's files, a whole secure profile whose router certificate names
    ``router``) and write the options file's copy, the arm's files beside it, the compose file and, for the
    plain profile, the Kubernetes manifests; DicError naming what is wrong, before anything is written."""
    import yaml

    from dicontrol.launch.container_manifests import (
        GENERATED,
        SYSTEM_FILE,
        compose_file,
        kube_config_map,
        kube_workloads,
        part_commands,
    )

    if not 0 < req.port < 65536:
        raise DicError(f"--port must be a TCP port 1..65535, got {req.port}")
    arm_files, arm_texts = arm_files_of(req.config, req.robot)
    secure = None
    if req.secure is not None:
        from dicontrol.security.profile import config_file, role_files

        secure = {name: role_files(req.secure, req.arm, name) for name, _ in part_commands(req.joints)}
        colon = [str(f) for files in secure.values() for f in files if ":" in str(f)]
        if colon:
            raise DicError(f"{colon[0]}: a compose volume cannot name a path with ':'; move the profile")
        missing = [str(f) for files in secure.values() for f in files if not f.is_file()]
        if missing:
            raise DicError(
                f"{req.secure} is not a whole secure profile: no {missing[0]} "
                f"(`dic certs --out {req.secure} --arm {req.arm} --host router --host 127.0.0.1 --owner 10001`)"
            )
        check_router_name(req.secure / "router.pem")
    out = req.out
    system_text = req.config.read_text()
    header = GENERATED.format(config=req.config, out=f"{out}" + (f" --secure {req.secure}" if req.secure else ""))
    copy = out / SYSTEM_FILE  # the compose file mounts it from beside itself
    if copy.exists() and copy.resolve() != req.config.resolve() and copy.read_text() != system_text:
        raise DicError(f"{copy} exists and differs from {req.config}: remove it, or make the files from it")
    written: list[Path] = []

    def write(path: Path, text: str) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(path)

    def dump(doc: object) -> str:
        return yaml.dump(doc, Dumper=MANIFEST_DUMPER, sort_keys=False, width=120)

    if copy.resolve() != req.config.resolve():
        write(copy, system_text)
        for name, text in zip(arm_files, arm_texts, strict=True):  # beside it, as the options file names them
            write(out / name, text)
    if secure is not None and req.secure is not None:
        write(
            out / "compose.yaml",
            header + dump(compose_file(req.joints, req.image, req.port, req.address, secure, arm_files)),
        )
        at = "127.0.0.1" if req.address == "0.0.0.0" else req.address
        return ManifestsWritten(
            tuple(written),
            f"{req.robot}: {req.joints} agents on TLS; tools connect with --connect tls/{at}:{req.port} "
            f"--zenoh-config {config_file(req.secure, req.arm, 'operator').resolve()} (Kubernetes files not written: "
            "mount each "
            f"role's files from a Secret, deploy/README.md)",
        )
    write(
        out / "compose.yaml",
        header + dump(compose_file(req.joints, req.image, req.port, req.address, arm_files=arm_files)),
    )
    write(out / "kube" / "system.yaml", header + dump(kube_config_map(system_text, arm_texts=arm_texts)))
    write(
        out / "kube" / "arm.yaml",
        header + "---\n".join(dump(d) for d in kube_workloads(req.joints, req.image, req.port, req.address, arm_files)),
    )
    return ManifestsWritten(
        tuple(written),
        f"{req.robot}: {req.joints} agents; `podman-compose -f {out / 'compose.yaml'} up` or "
        f"`kubectl apply -f {out / 'kube'}` (deploy/README.md)",
    )
