"""The Markdown report is built from the experiments' own result maps (one piece, synthetic input)."""

from orchestrator.experiments.report import render_report


def _results():
    static = {"q0": [0.5, -1.3], "task": ["x", "z"], "K_desired": [[400.0, 0.0], [0.0, 250.0]],
              "K_pd_only_prediction": [[996.6, 326.8], [326.8, 290.4]],
              "with_decoupler": {"error_vs_desired": 0.0009, "K_eff": [[399.6, -0.5], [-0.4, 249.8]]},
              "without_decoupler": {"error_vs_desired": 1.603, "error_vs_pd_only_prediction": 0.0006,
                                    "K_eff": [[995.5, 326.7], [325.2, 290.3]]}}
    step = {"axis": "x", "window_s": 2.0, "tolerance": 0.03, "passed": True,
            "rms_error_relative": {"x": 0.0193, "z": 0.0123}, "rms_error": {"x": 1.9e-4, "z": 1.2e-4}}
    rows = [{"correction": c, "displacement_target": d, "K_eff": k, "K_eq39": k, "error": k / 400 - 1}
            for c, d, k in ((False, 0.003, 398.2), (False, 0.1, 257.7), (True, 0.003, 400.0), (True, 0.1, 400.1))]
    return {"planar2r": {"static": static, "step": step, "step_foh": {**step, "rms_error_relative": {"x": 0.0163,
                                                                                                     "z": 0.0095}},
                         "large": {"rows": rows}}}


def test_report_has_the_summary_row_tables_and_figure_links():
    """Each measured number appears, rounded as printed, and every figure is linked by relative path."""
    md = render_report(_results())
    assert "| planar2r | 0.09 % | 160.30 % | 0.06 % | 1.93 % / 1.63 % | -35.58 % / 0.03 % |" in md
    assert "| K[x,z] | 0.00 | -0.50 | 326.70 | 326.80 |" in md
    assert "| 0.1 | 257.7 (-35.58 %) | 257.7 | 400.1 (0.03 %) |" in md
    for fig in ("planar2r/static-stiffness/force_displacement.png", "planar2r/step-response/step_response.png",
                "planar2r/step-response-extrapolated/step_response.png",
                "planar2r/large-displacement/large_displacement.png"):
        assert f"]({fig})" in md
    assert "coupling into the other coordinates, RMS against theory: z: 0.120 mm." in md
    assert "Redundancy" not in md  # planar2r has none
