"""Every default the command line shows and applies is SystemConfig's: options default to "not given"."""

from dataclasses import replace

from dicontrol.cli.main import build_parser_and_commands
from dicontrol.config.system_config import default_of
from dicontrol.model.robots import REPORT_ROBOTS
from dicontrol.options.system_options import config_from_args
from orchestrator.resolve import resolve_config


def test_a_command_without_system_flags_gives_systemconfigs_own_configuration():
    """Without system flags a command gets SystemConfig's own configuration (a soak's in real time); flags win."""
    parser, _ = build_parser_and_commands()
    args = parser.parse_args(["up", "--robot", "panda"])
    assert args.rate is None and args.mode is None and args.peer_hold is None  # not given
    assert config_from_args(args) == replace(resolve_config("panda"), arm=args.arm)
    soak = parser.parse_args(["soak", "--robot", "panda"])
    assert config_from_args(soak).mode == "realtime"  # a soak's own default
    given = parser.parse_args(["up", "--robot", "panda", "--rate", "500", "--decoupler-rate", "50"])
    assert (config_from_args(given).rate_hz, config_from_args(given).decoupler_rate_hz) == (500.0, 50.0)


def test_the_help_states_systemconfigs_defaults():
    """The numbers in the help are read from SystemConfig, so they cannot drift from it."""
    _, commands = build_parser_and_commands()
    text = " ".join(commands["up"].format_help().split())
    for phrase, field in (
        ("control rate, Hz (default {:g})", "rate_hz"),
        ("decoupler rate, Hz (default {:g})", "decoupler_rate_hz"),
        ("gain scheduling rate, Hz (default {:g})", "schedule_rate_hz"),
        ("physics rate, Hz (default {:g})", "physics_rate_hz"),
        ("(default {})", "peer_hold"),
    ):
        assert phrase.format(default_of(field)) in text, phrase
    # the command line's --pd-loop default is auto, chosen per run (dicontrol/config/pd_loop_choice.py); a
    # SystemConfig built in code keeps the agent split
    assert "auto (default): agent in lockstep" in text and default_of("pd_loop") == "agent"
    soak = " ".join(commands["soak"].format_help().split())
    assert "never waits (default realtime)" in soak


def test_the_commands_own_defaults_are_command_defaults():
    """The commands' own parameters (not a system's) default to command_defaults' values, help included."""
    from dicontrol.config import command_defaults as d

    parser, commands = build_parser_and_commands()
    for argv, attribute, value in (
        (["experiment", "delay-margin", "--robot", "planar3r"], "max_delay", d.MAX_DELAY_S),
        (["experiment", "delay-margin", "--robot", "planar3r"], "run_s", d.MARGIN_RUN_S),
        (["experiment", "splits", "--robot", "planar3r"], "realtime_s", d.REALTIME_S),
        (["experiment", "decoupler-rate", "--robot", "planar3r"], "rates", d.DECOUPLER_RATES_HZ),
        (["report"], "robots", ",".join(REPORT_ROBOTS)),
        (["fuzz", "--robot", "planar3r"], "messages", d.FUZZ_MESSAGES),
        (["soak", "--robot", "planar3r"], "minutes", d.SOAK_MINUTES),
        (["bench", "--robot", "planar3r"], "steps", d.BENCH_STEPS),
        (["manifests", "--config", "x.yaml", "--out", "o"], "port", d.ROUTER_PORT),
        (["up", "--robot", "planar3r", "--live"], "live", d.LIVE_PORT),
    ):
        assert getattr(parser.parse_args(argv), attribute) == value, argv
    text = " ".join(commands["experiment delay-margin"].format_help().split())
    assert f"(default {d.MAX_DELAY_S:g})" in text


def test_the_library_functions_default_to_the_same_values():
    """The functions the commands call take their defaults from the same homes (command_defaults, coupler.path's
    shapes), so that calling the library gives what the command gives."""
    import inspect
    from pathlib import Path

    from coupler.path import SHAPES
    from dicontrol.bench.bench import run_bench
    from dicontrol.config import command_defaults as d
    from dicontrol.experiments.delay_margin import run_delay_margin
    from dicontrol.experiments.path_following import run_path
    from dicontrol.experiments.realtime_hold import run_realtime_hold
    from dicontrol.experiments.report import run_report
    from dicontrol.experiments.soak import run_soak
    from dicontrol.experiments.splits import realtime_cost, split_lockstep
    from dicontrol.fuzz.campaign import run_fuzz
    from dicontrol.launch.status_watch import status_frames

    def default(fn, name):
        return inspect.signature(fn).parameters[name].default

    for fn, name, value in (
        (run_delay_margin, "max_delay_s", d.MAX_DELAY_S),
        (split_lockstep, "max_delay_s", d.MAX_DELAY_S),
        (realtime_cost, "seconds", d.REALTIME_S),
        (status_frames, "interval_s", d.STATUS_INTERVAL_S),
        (run_report, "out_dir", Path(d.REPORT_OUT)),
        (run_soak, "minutes", d.SOAK_MINUTES),
        (run_soak, "sample_s", d.SOAK_SAMPLE_S),
        (run_fuzz, "messages", d.FUZZ_MESSAGES),
        (run_bench, "steps", d.BENCH_STEPS),
        (run_realtime_hold, "duration_s", d.HOLD_S),
        (run_realtime_hold, "pushes", d.HOLD_PUSHES),
        (run_path, "shape", SHAPES[0]),
    ):
        assert default(fn, name) == value, (fn.__name__, name)
    parser, _ = build_parser_and_commands()
    shape = next(
        a for a in parser.parse_args(["experiment", "path", "--robot", "planar3r"]).__dict__.items() if a[0] == "shape"
    )
    assert shape[1] == SHAPES[0]
