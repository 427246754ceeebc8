"""`dic optimize-posture` on its default path: the text and the JSON of one search, and its refusals."""

import json
import re

import numpy as np

from dicontrol.cli.main import main


def test_the_search_prints_both_postures_and_the_command_that_measures_the_new_one(capsys):
    """grla (one extra coordinate): the posture after is no worse by the objective, the printed command takes it
    back with --q0=, and --json gives the same search."""
    assert main(["optimize-posture", "--robot", "grla"]) == 0
    text = capsys.readouterr().out
    errors = [float(e) for e in re.findall(r"PD-only stiffness error ([0-9.]+) %", text)]
    assert len(errors) == 2 and errors[1] <= errors[0]
    q0 = re.search(r"dic experiment static-stiffness --robot grla --q0=(\S+)", text).group(1)
    assert main(["optimize-posture", "--robot", "grla", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["objective"] == "pd-error" and found["free_coordinate"] == "q2"
    assert found["after"]["pd_only_error"] <= found["before"]["pd_only_error"]
    assert np.allclose([float(v) for v in q0.split(",")], found["after"]["q"], atol=5e-5)
    assert found["after"]["q2"] == found["after"]["q"][2]


def test_settings_the_search_does_not_apply_to_are_refused(capsys):
    """--no-decoupler and a condition bound not above 1 exit 2, saying why."""
    assert main(["optimize-posture", "--robot", "planar3r", "--no-decoupler"]) == 2
    assert "--no-decoupler does not apply to optimize-posture" in capsys.readouterr().err
    assert main(["optimize-posture", "--robot", "planar3r", "--max-condition", "1"]) == 2
    assert "--max-condition must be > 1" in capsys.readouterr().err
