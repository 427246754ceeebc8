"""The container files: deploy/compose.yaml and deploy/kube/*.yaml are what `dic manifests` makes of
deploy/system.yaml, one container per part; the orchestrator's options file and the parts' environment
variables are read as the command line would be. (deploy/test-containers runs them on podman.)"""

import argparse
import os
from pathlib import Path

import pytest
import yaml

from dicontrol.cli.main import build_parser, main
from dicontrol.common.errors import DicError
from dicontrol.options.options_file import OWN, file_arguments, with_options_file
from dicontrol.options.system_options import bus_options, config_from_args

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"


def _body(path: Path) -> str:
    """A generated file without its two header lines (they name the --out folder it was written to)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# Made by `dic manifests"), path
    return "\n".join(lines[2:])


def test_committed_files_are_what_dic_manifests_makes(tmp_path):
    """The committed deploy files are, header aside, what dic manifests makes of deploy/system.yaml today."""
    assert main(["manifests", "--config", str(DEPLOY / "system.yaml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "system.yaml").read_text() == (DEPLOY / "system.yaml").read_text()
    for name in ("compose.yaml", "kube/system.yaml", "kube/arm.yaml"):
        assert _body(tmp_path / name) == _body(DEPLOY / name), f"deploy/{name} is stale: run the command in its header"


def _panda(tmp_path: Path) -> Path:
    system = tmp_path / "panda.yaml"
    system.write_text(
        "robot: panda\nstiffness: [500, 500, 500, 30, 30, 30, 5]\nmode: realtime\nq0: [0, -0.5, 0, -2.0, 0, 1.6, 0.8]\n"
    )  # negative numbers in a list
    assert main(["manifests", "--config", str(system), "--out", str(tmp_path / "out"), "--port", "17447"]) == 0
    return tmp_path / "out"


def test_compose_has_one_service_per_part_on_its_own_network(tmp_path):
    """The compose file has one service per part, each with an address of its own, connecting to the router."""
    compose = yaml.safe_load((_panda(tmp_path) / "compose.yaml").read_text())["services"]
    assert list(compose) == ["router", "orchestrator", "plant"] + [f"agent{i}" for i in range(7)]
    assert compose["router"]["ports"] == ["127.0.0.1:17447:7447"]  # this host's tools only, by default
    for name, service in compose.items():
        assert "network_mode" not in service  # each container gets an address of its own
        assert service["image"].startswith("localhost/dic:")
        if name != "router":
            assert service["environment"]["DIC_CONNECT"] == "tcp/router:7447"
    assert compose["agent6"]["command"] == ["agent", "--joint", "6"]
    assert compose["orchestrator"]["volumes"] == ["./system.yaml:/etc/dic/system.yaml:ro"]
    assert (tmp_path / "out" / "system.yaml").read_text().startswith("robot: panda")


def test_kube_has_a_deployment_per_part_a_service_and_the_configmap(tmp_path):
    """The Kubernetes files hold a deployment per part, a service for the router and the configuration map."""
    out = _panda(tmp_path)
    docs = list(yaml.safe_load_all((out / "kube" / "arm.yaml").read_text()))
    deployments = [d for d in docs if d["kind"] == "Deployment"]
    assert [d["metadata"]["name"] for d in deployments] == (
        ["dic-router", "dic-orchestrator", "dic-plant"] + [f"dic-agent{i}" for i in range(7)]
    )
    for d in deployments:
        assert d["spec"]["replicas"] == 1 and d["spec"]["strategy"]["type"] == "Recreate"
        assert d["spec"]["selector"]["matchLabels"].items() <= d["spec"]["template"]["metadata"]["labels"].items()
    agent = deployments[-1]["spec"]["template"]["spec"]
    assert agent["containers"][0]["args"] == ["agent", "--joint", "6"]
    assert "podAntiAffinity" in agent["affinity"]
    router_port = deployments[0]["spec"]["template"]["spec"]["containers"][0]["ports"][0]
    assert (router_port["hostPort"], router_port["hostIP"]) == (17447, "127.0.0.1")
    (service,) = [d for d in docs if d["kind"] == "Service"]
    assert service["metadata"]["name"] == "dic-router" and service["spec"]["selector"] == {"dic/part": "router"}
    config_map = yaml.safe_load((out / "kube" / "system.yaml").read_text())
    assert config_map["data"]["connect"] == "tcp/dic-router:7447"
    assert yaml.safe_load(config_map["data"]["system.yaml"])["robot"] == "panda"


def test_manifests_keep_a_different_options_file_and_check_the_port(tmp_path, capsys):
    """dic manifests keeps an options file in --out that differs, exiting 2, and refuses a port that is no TCP port."""
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "system.yaml").write_text("robot: panda\n")
    (tmp_path / "arm.yaml").write_text("robot: planar3r\n")
    assert main(["manifests", "--config", str(tmp_path / "arm.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert "exists and differs" in capsys.readouterr().err
    assert (tmp_path / "out" / "system.yaml").read_text() == "robot: panda\n"
    arm = str(tmp_path / "arm.yaml")
    assert main(["manifests", "--config", arm, "--out", str(tmp_path / "o2"), "--port", "0"]) == 2
    assert "--port must be a TCP port" in capsys.readouterr().err


def test_manifests_refuse_a_bad_options_file(tmp_path, capsys):
    """dic manifests refuses an options file the orchestrator would refuse, with the reason, and writes nothing."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: planar3r\nstiffness: [1, 2]\n")
    assert main(["manifests", "--config", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "stiffness needs 3 values" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing written for a configuration the orchestrator would refuse


def test_an_imported_arm_goes_into_the_containers_with_its_files(tmp_path, capsys):
    """The options file names the arm's settings file below its folder: the files are copied beside the
    compose file, mounted into the orchestrator (which runs there and serves them to the others), and put in
    the ConfigMap for Kubernetes; an absolute path is refused."""
    import shutil

    from dicontrol.model.robots import get_robot

    (tmp_path / "arms").mkdir()
    shutil.copy(get_robot("planar2r").model_path, tmp_path / "arms" / "two.xml")
    (tmp_path / "arms" / "two.yaml").write_text(
        "name: two\nmodel: two.xml\nee_site: ee\ntask: [x, z]\nq0: [0.5, -1.3]\nstiffness: [400, 250]\n"
    )
    options = tmp_path / "system.yaml"
    options.write_text("robot: arms/two.yaml\n")
    out = tmp_path / "out"
    assert main(["manifests", "--config", str(options), "--out", str(out)]) == 0
    assert (out / "arms" / "two.yaml").read_bytes() == (tmp_path / "arms" / "two.yaml").read_bytes()
    assert (out / "arms" / "two.xml").read_bytes() == (tmp_path / "arms" / "two.xml").read_bytes()
    orchestrator = yaml.safe_load((out / "compose.yaml").read_text())["services"]["orchestrator"]
    assert orchestrator["working_dir"] == "/etc/dic"
    assert orchestrator["volumes"] == [
        "./system.yaml:/etc/dic/system.yaml:ro",
        "./arms/two.yaml:/etc/dic/arms/two.yaml:ro",
        "./arms/two.xml:/etc/dic/arms/two.xml:ro",
    ]
    assert len(yaml.safe_load((out / "compose.yaml").read_text())["services"]) == 5  # router, orch., plant, 2 agents
    config_map = yaml.safe_load((out / "kube" / "system.yaml").read_text())
    assert config_map["data"]["arm-file-1"] == (tmp_path / "arms" / "two.xml").read_text()
    options.write_text(f"robot: {tmp_path / 'arms' / 'two.yaml'}\n")
    assert main(["manifests", "--config", str(options), "--out", str(tmp_path / "out2")]) == 2
    assert "must be a path below the options file's folder" in capsys.readouterr().err


def _orchestrator(argv: list[str]) -> argparse.Namespace:
    return with_options_file(build_parser(), argv)


def test_options_file_reads_as_the_flags_and_the_command_line_wins(tmp_path):
    """An options file reads as the same flags would, relative paths beside it, and a flag on the command line wins."""
    system = tmp_path / "system.yaml"
    (tmp_path / "links.yaml").write_text("- link: sense\n  loss: 1%\n")
    system.write_text(
        "robot: planar3r\nstiffness: [300, 200, 10]\ndecoupler_rate: 200\nno-decoupler: false\n"
        "stiffness-correction: true\nimpair: ['angle:delay=2ms', 'cmd:1:loss=1%']\n"
        "q0: [0.3, -1.2, 0.5]\nimpair_file: links.yaml\npd_loop: drive\n"
    )
    args = _orchestrator(["orchestrator", "--config", str(system), "--damping", "50,40,2"])
    assert (args.robot, args.stiffness, args.damping) == ("planar3r", (300.0, 200.0, 10.0), (50.0, 40.0, 2.0))
    assert args.decoupler_rate == 200.0 and args.stiffness_correction and not args.no_decoupler
    assert args.impair == ["angle:delay=2ms", "cmd:1:loss=1%"]
    assert args.q0 == (0.3, -1.2, 0.5)
    assert args.impair_file == tmp_path / "links.yaml"  # a relative path is the options file's neighbour
    cfg = config_from_args(args)
    assert cfg.decoupler_rate_hz == 200.0 and len(cfg.impairments) == 3  # the file's two and the impair file's
    assert cfg.pd_loop == "drive"
    assert _orchestrator(["orchestrator", "--config", str(system), "--stiffness", "1,2,3"]).stiffness == (1.0, 2.0, 3.0)


@pytest.mark.parametrize(
    "text, message",
    [
        ("robot: planar3r\nbogus: 1\n", "unknown option 'bogus'"),
        ("robot: planar3r\nconfig: other.yaml\n", "unknown option 'config'"),
        ("robot: planar3r\nno_decoupler: yes please\n", "no_decoupler is a switch"),
        ("robot: [planar3r, [x]]\n", "robot takes a number or text"),
        ("- robot\n", "must hold a map"),
        ("robot: [\n", "is not valid YAML"),
        ("robot: planar3r\nmode: off\n", "mode takes a value, got False"),
        ("robot: planar3r\nmode: bogus\n", "mode must be one of lockstep, realtime"),
        ("robot: planar3r\nseed: 1.5\n", "seed: invalid literal for int"),
        ("robot: planar3r\npd-loop: fpga\n", "pd-loop must be one of auto, agent, drive"),
        ("robot: planar3r\nstiffness: abc\n", "stiffness: expected comma-separated numbers"),
    ],
)
def test_options_file_errors_name_the_file_and_the_key(tmp_path, text, message):
    """Each error in an options file is refused with a message naming the file and the key."""
    path = tmp_path / "system.yaml"
    path.write_text(text)
    with pytest.raises(DicError, match=message) as err:
        file_arguments(path, build_parser().commands["orchestrator"], OWN)
    assert str(path) in str(err.value)


def test_orchestrator_refuses_both_config_forms_and_a_missing_file(tmp_path, capsys):
    """The orchestrator exits 2 on an options file it cannot read, and on --config given with --config-json."""
    assert main(["orchestrator", "--config", str(tmp_path / "none.yaml")]) == 2
    assert "cannot read the options file" in capsys.readouterr().err
    (tmp_path / "s.yaml").write_text("robot: planar3r\n")
    assert main(["orchestrator", "--config", str(tmp_path / "s.yaml"), "--config-json", "{}"]) == 2
    assert "not both" in capsys.readouterr().err


def test_parts_take_their_endpoint_arm_and_zenoh_file_from_the_environment(monkeypatch, tmp_path):
    """The parts take their endpoints, arm and Zenoh file from DIC_* variables; a flag given wins over a variable."""
    monkeypatch.setenv("DIC_CONNECT", "tcp/router:7447, tcp/backup:7447")
    monkeypatch.setenv("DIC_ARM", "left")
    monkeypatch.setenv("DIC_ZENOH_CONFIG", str(tmp_path / "agent.json5"))
    args = build_parser().parse_args(["agent", "--joint", "0"])
    opts = bus_options(args)
    assert opts.connect == ("tcp/router:7447", "tcp/backup:7447")
    assert args.arm == "left" and opts.config_file == tmp_path / "agent.json5"
    flags = build_parser().parse_args(["agent", "--joint", "0", "--connect", "tcp/a:1", "--arm", "right"])
    assert bus_options(flags).connect == ("tcp/a:1",) and flags.arm == "right"  # a flag wins
    assert build_parser().parse_args(["status"]).arm == "left"  # every command's --arm, not only the parts'


def test_dic_up_does_not_hand_the_variables_to_the_parts_it_starts(monkeypatch):
    """`dic up` gives its parts their endpoints and arm itself; a container's variables must not reach them."""
    import dicontrol.launch.launcher as launcher

    monkeypatch.setenv("DIC_ZENOH_CONFIG", "/nonexistent/client.json5")
    monkeypatch.setenv("DIC_CONNECT", "tcp/elsewhere:7447")
    seen = {}

    class Stop(Exception):
        pass

    def fake_system(endpoint, log_file=None, env=None):
        seen.update(env)
        raise Stop

    monkeypatch.setattr(launcher, "System", fake_system)
    from orchestrator.resolve import resolve_config

    with pytest.raises(Stop):
        launcher.launch(resolve_config("planar2r"), "tcp/127.0.0.1:1")
    assert "DIC_ZENOH_CONFIG" not in seen and "DIC_CONNECT" not in seen and seen["PYTHONUNBUFFERED"] == "1"


def test_secure_compose_gives_each_part_its_own_role_files_only(tmp_path, capsys):
    """The secure compose file mounts each part's own role files only; an incomplete or misnamed profile is refused."""
    from dicontrol.security.profile import MAX_JOINTS, give_to, make_profile

    certs = tmp_path / "certs"
    make_profile(certs, hosts=("router", "127.0.0.1"))
    out = tmp_path / "secure"
    assert main(["manifests", "--config", str(DEPLOY / "system.yaml"), "--out", str(out), "--secure", str(certs)]) == 0
    assert not (out / "kube").exists()  # the Kubernetes files are not made for the secure profile
    services = yaml.safe_load((out / "compose.yaml").read_text())["services"]
    assert services["router"]["command"] == ["router", "--listen", "tls/0.0.0.0:7447"]
    assert services["router"]["environment"] == {"DIC_ZENOH_CONFIG": str(certs.resolve() / "router.json5")}
    assert str(certs.resolve() / "users.txt") in " ".join(services["router"]["volumes"])
    agent = services["agent1"]
    assert agent["environment"] == {
        "DIC_CONNECT": "tls/router:7447",
        "DIC_ZENOH_CONFIG": str(certs.resolve() / "arm" / "agent1.json5"),
    }
    mounted = {v.split(":")[0] for v in agent["volumes"]}
    assert mounted == {
        str(certs.resolve() / f) for f in ("ca.pem", "arm/agent1.pem", "arm/agent1.key", "arm/agent1.json5")
    }
    assert "--zenoh-config" in capsys.readouterr().out  # how the host's tools connect
    (certs / "arm" / "plant.key").unlink()
    assert main(["manifests", "--config", str(DEPLOY / "system.yaml"), "--out", str(out), "--secure", str(certs)]) == 2
    assert "not a whole secure profile" in capsys.readouterr().err
    make_profile(certs, hosts=("127.0.0.1",), force=True)
    assert main(["manifests", "--config", str(DEPLOY / "system.yaml"), "--out", str(out), "--secure", str(certs)]) == 2
    assert "not valid for the name router" in capsys.readouterr().err
    uid = 12345 if os.geteuid() == 0 else os.getuid()  # another user where allowed (root), else oneself
    count = give_to(certs, uid, uid)
    assert count == 2 * (MAX_JOINTS + 3) + 1  # key and json5 of router, orchestrator, plant, every agent; users.txt
    assert (certs / "arm" / "agent3.key").stat().st_uid == uid and (certs / "users.txt").stat().st_uid == uid
    for kept in ("ca.pem", "ca.key", "arm/agent3.pem", "arm/operator.key", "arm/viewer.json5"):
        assert (certs / kept).stat().st_uid == os.getuid(), kept
