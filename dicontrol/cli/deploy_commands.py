"""`dic manifests`: the compose file and Kubernetes manifests of one arm, from its options file."""

from __future__ import annotations

import argparse
from importlib.metadata import version
from pathlib import Path

from dicontrol.common.errors import DicError
from dicontrol.options.command_parser import CommandParser

DEFAULT_IMAGE = f"localhost/dic:{version('dicontrol')}"  # what deploy/build-image tags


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


_ManifestDumper = _manifest_dumper()


def _check_router_name(path: Path) -> None:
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


def _arm_files(config: Path, robot: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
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


def cmd_manifests(args: argparse.Namespace, parser: CommandParser) -> int:
    """`dic manifests`; ``parser`` is `dic`'s, which reads the options file as the orchestrator will."""
    import yaml

    from dicontrol.launch.container_manifests import (
        GENERATED,
        SYSTEM_FILE,
        compose_file,
        kube_config_map,
        kube_workloads,
    )
    from dicontrol.options.options_file import with_options_file
    from dicontrol.options.system_options import config_from_args

    if not 0 < args.port < 65536:
        raise DicError(f"--port must be a TCP port 1..65535, got {args.port}")
    parsed = with_options_file(parser, ["orchestrator", "--config", str(args.config)])
    if not parsed.robot:
        raise DicError(f"{args.config} must name the robot (robot: planar3r, ...)")
    arm_files, arm_texts = _arm_files(args.config, parsed.robot)
    if arm_files:  # the orchestrator reads it from the options file's folder: so does the check here
        parsed.robot = str(args.config.parent / parsed.robot)
    joints = len(config_from_args(parsed).q0)
    secure = None
    if args.secure is not None:
        from dicontrol.launch.container_manifests import part_commands
        from dicontrol.security.profile import role_files

        secure = {name: role_files(args.secure, name) for name, _ in part_commands(joints)}
        colon = [str(f) for files in secure.values() for f in files if ":" in str(f)]
        if colon:
            raise DicError(f"{colon[0]}: a compose volume cannot name a path with ':'; move the profile")
        missing = [str(f) for files in secure.values() for f in files if not f.is_file()]
        if missing:
            raise DicError(
                f"{args.secure} is not a whole secure profile: no {missing[0]} "
                f"(`dic certs --out {args.secure} --host router --host 127.0.0.1 --owner 10001`)"
            )
        _check_router_name(args.secure / "router.pem")
    out: Path = args.out
    system_text = args.config.read_text()
    header = GENERATED.format(config=args.config, out=f"{out}" + (f" --secure {args.secure}" if args.secure else ""))

    def write(path: Path, text: str) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")

    copy = out / SYSTEM_FILE  # the compose file mounts it from beside itself
    if copy.exists() and copy.resolve() != args.config.resolve() and copy.read_text() != system_text:
        raise DicError(f"{copy} exists and differs from {args.config}: remove it, or make the files from it")

    def dump(doc: object) -> str:
        return yaml.dump(doc, Dumper=_ManifestDumper, sort_keys=False, width=120)

    if copy.resolve() != args.config.resolve():
        write(copy, system_text)
        for name, text in zip(arm_files, arm_texts, strict=True):  # beside it, as the options file names them
            write(out / name, text)
    if secure is not None:
        write(
            out / "compose.yaml",
            header + dump(compose_file(joints, args.image, args.port, args.address, secure, arm_files)),
        )
        at = "127.0.0.1" if args.address == "0.0.0.0" else args.address
        print(
            f"{parsed.robot}: {joints} agents on TLS; tools connect with --connect tls/{at}:{args.port} "
            f"--zenoh-config {args.secure.resolve()}/operator.json5 (Kubernetes files not written: mount each "
            f"role's files from a Secret, deploy/README.md)"
        )
        return 0
    write(
        out / "compose.yaml",
        header + dump(compose_file(joints, args.image, args.port, args.address, arm_files=arm_files)),
    )
    write(out / "kube" / "system.yaml", header + dump(kube_config_map(system_text, arm_texts=arm_texts)))
    write(
        out / "kube" / "arm.yaml",
        header + "---\n".join(dump(d) for d in kube_workloads(joints, args.image, args.port, args.address, arm_files)),
    )
    print(
        f"{parsed.robot}: {joints} agents; `podman-compose -f {out / 'compose.yaml'} up` or "
        f"`kubectl apply -f {out / 'kube'}` (deploy/README.md)"
    )
    return 0
