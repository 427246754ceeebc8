"""The Markdown report is built from the experiments' own result maps (one piece, synthetic input)."""

from dicontrol.experiments.report import render_report


def _results():
    static = {
        "q0": [0.5, -1.3],
        "task": ["x", "z"],
        "K_desired": [[400.0, 0.0], [0.0, 250.0]],
        "K_pd_only_prediction": [[996.6, 326.8], [326.8, 290.4]],
        "with_decoupler": {"error_vs_desired": 0.0009, "K_eff": [[399.6, -0.5], [-0.4, 249.8]]},
        "without_decoupler": {
            "error_vs_desired": 1.603,
            "error_vs_pd_only_prediction": 0.0006,
            "K_eff": [[995.5, 326.7], [325.2, 290.3]],
        },
    }
    step = {
        "axis": "x",
        "window_s": 2.0,
        "tolerance": 0.03,
        "passed": True,
        "rms_error_relative": {"x": 0.0193, "z": 0.0123},
        "rms_error": {"x": 1.9e-4, "z": 1.2e-4},
    }
    rows = [
        {"correction": c, "displacement_target": d, "K_eff": k, "K_eq39": k, "error": k / 400 - 1}
        for c, d, k in ((False, 0.003, 398.2), (False, 0.1, 257.7), (True, 0.003, 400.0), (True, 0.1, 400.1))
    ]
    return {
        "planar2r": {
            "static": static,
            "step": step,
            "step_foh": {**step, "rms_error_relative": {"x": 0.0163, "z": 0.0095}},
            "large": {"rows": rows},
        }
    }


def test_report_has_the_summary_row_tables_and_figure_links():
    """Each measured number appears, rounded as printed, and every figure is linked by relative path."""
    md = render_report(_results())
    assert "| planar2r | 0.09 % | 160.30 % | 0.06 % | 1.93 % / 1.63 % | - | -35.58 % / 0.03 % at 0.1 |" in md
    assert "| K[x,z] | 0.00 | -0.50 | 326.70 | 326.80 |" in md
    assert "| 0.1 | 257.7 (-35.58 %) | 257.7 | 400.1 (0.03 %) |" in md
    for fig in (
        "planar2r/static-stiffness/force_displacement.png",
        "planar2r/step-response/step_response.png",
        "planar2r/step-response-extrapolated/step_response.png",
        "planar2r/large-displacement/large_displacement.png",
    ):
        assert f"]({fig})" in md
    assert "coupling into the other coordinates, RMS against theory: z: 0.120 mm." in md
    assert "Redundancy" not in md  # planar2r has none


def test_report_gives_big_stiffness_matrices_as_blocks_and_measured_redundancy_choices():
    """A 6-D task's matrices are code blocks; each redundancy choice measured gets its row."""
    r = _results()["planar2r"]
    task = ["x", "y", "z", "rx", "ry", "rz"]
    eye = [[float(i == j) for j in range(6)] for i in range(6)]
    static = {
        **r["static"],
        "task": task,
        "task_all": [*task, "q2"],
        "K_desired": eye,
        "K_pd_only_prediction": eye,
        "with_decoupler": {"error_vs_desired": 0.0008, "K_eff": eye},
        "without_decoupler": {
            "error_vs_desired": 3.386,
            "error_vs_pd_only_prediction": 0.0449,
            "compliance_error_vs_pd_only_prediction": 0.006,
            "K_eff": eye,
        },
    }
    posture = {
        "q_before": [0.0] * 7,
        "q_after": [0.1] * 7,
        "coupling_before": 0.5,
        "coupling_after": 0.4,
        "pd_error_before": 3.0,
        "pd_error_after": 2.0,
    }
    md = render_report(
        {
            "panda": {
                **r,
                "static": static,
                "static_nullspace": static,
                "posture": {"pd-error": posture, "coupling": posture},
            }
        }
    )
    assert "| panda | 0.08 % | 338.60 % | 0.60 % |" in md  # the PD-only column is the compliance error
    assert "desired (order x, y, z, rx, ry, rz):" in md and "```" in md
    assert "| start posture, self-motion held in the nullspace | 0.08 % | 338.60 % | 0.60 % |" in md
    assert "posture found by the pd-error search" not in md  # not measured in this input


def test_report_has_the_robustness_section_with_margins_and_the_impaired_step():
    """Delay margins, predicted beside measured, their ratio, and the impaired step beside the clean one."""
    r = _results()["planar2r"]
    margin = {"predicted_margin_s": 0.051, "measured_margin_s": 0.052, "relative_difference": 0.0196}
    local = {"predicted_margin_s": 0.001, "measured_margin_s": 0.001, "relative_difference": None, "resolved": False}
    impaired = {**r["step"], "rms_error_relative": {"x": 0.0915, "z": 0.01}, "passed": False}
    md = render_report({"planar2r": {**r, "margin_angle": margin, "margin_local": local, "step_impaired": impaired}})
    assert "| peer angles (decoupler) | 51 ms | 52 ms | +2.0 % |" in md
    assert "| own sense and cmd (PD and torque loops) | 1 ms | 1 ms | not resolved (one step) |" in md
    assert "tolerate at least 52 times the delay" in md
    assert "| held decoupler | 1.93 % | 9.15 % |" in md
    assert "](planar2r/delay-margin-angle/stability_map.png)" in md


def test_report_compares_the_two_splits_with_their_figure():
    """Each split's stiffness, both step responses, both margins and the real-time cost, as measured."""

    def split(static, held, second, angle, local, late, plant, agent):
        return {
            "static_error_vs_desired": static,
            "step_rms_relative": held,
            "step_passed": held < 0.03,
            "step_second_order_rms_relative": second,
            "step_second_order_passed": second < 0.03,
            "delay_margin": {
                "angle": {"predicted_s": angle, "measured_s": angle, "relative_difference": 0.0},
                "local": {"predicted_s": local, "measured_s": local, "relative_difference": 0.0},
            },
            "realtime": {
                "late_share": late,
                "sim_over_wall": 0.998,
                "cpu_ms_per_sim_s": {"plant": plant},
                "cpu_ms_per_sim_s_total": plant + 3 * agent,
                "cpu_ms_per_sim_s_agent_mean": agent,
            },
        }

    r = _results()["planar2r"]
    splits = {
        "robot": "planar2r",
        "splits": {
            "agent": split(0.0012, 0.0444, 0.0140, 0.050, 0.001, 0.025, 310, 240),
            "drive": split(0.0009, 0.0900, 0.0251, 0.031, 0.020, 0.0, 420, 35),
        },
    }
    md = render_report({"planar2r": {**r, "splits": splits}})
    assert "| planar2r | `--pd-loop agent` | `--pd-loop drive` |" in md
    assert "| step response, RMS against eq. 24, held decoupler | 4.44 % | 9.00 % |" in md
    assert "| step response, RMS against eq. 24, second-order peer extrapolation | 1.40 % | 2.51 % |" in md
    assert "| own loop's links' delay margin, predicted / measured | 1 ms / 1 ms | 20 ms / 20 ms |" in md
    assert "| real time: late command periods | 2.500 % | 0.000 % |" in md
    assert "| real time: CPU per simulated second, plant / one agent (mean) | 310 / 240 ms | 420 / 35 ms |" in md
    assert "](planar2r/splits/splits.png)" in md
    assert "`--pd-loop`" not in render_report(_results())  # not measured: no section


def test_report_has_the_contact_section():
    """The pressed arm's force with and without the decoupler beside the theory, the approach, the margins."""
    r = _results()["planar2r"]
    phase = {
        "force_measured_n": 1.864,
        "force_predicted_n": 1.852,
        "relative_error": 0.0065,
        "force_estimated_n": 1.8641,
        "settle_s": 1.02,
        "touch_s": 0.51,
        "peak_over_steady": 1.58,
        "bounces": 0,
    }
    contact = {
        "surface": "box:x=1",
        "depth_m": 0.005,
        "decoupler": phase,
        "pd_only": {**phase, "force_measured_n": 5.417, "force_predicted_n": 5.511, "relative_error": -0.0171},
        "margins": [{"link": "angle", "predicted_s": 0.049, "measured_s": 0.05}],
    }
    md = render_report({"planar2r": {**r, "contact": contact}})
    assert "| with the decoupler | 1.864 N | 1.852 N | 0.65 % | 1.864 N | 1.02 s |" in md
    assert "| PD loops alone | 5.417 N | 5.511 N | -1.71 % |" in md
    assert "peak force 1.58 times the steady one, 0 bounces" in md
    assert "| peer angles (decoupler) | 49 ms | 50 ms |" in md
    assert "](planar2r/contact/contact.png)" in md and "](planar2r/contact/margin_angle.png)" in md
