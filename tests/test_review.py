"""The design review (scripts/review_design.py): its figures are the ones the README and the issues quote."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from infante_control.design.review import mpc_linear_law, mpc_point_review
from infante_control.mpc.autopilot import MpcAutopilot, load_preset
from infante_sim.params import load_parameters

warnings.filterwarnings("ignore", message="Solution may be inaccurate")
REPO = Path(__file__).resolve().parent.parent
PARAMS = load_parameters()


def test_the_seed_preset_is_unstable_before_any_constraint_is_reached():
    """The seed's own A, B at Ts 0.01 s, Hp 10, Hu 2, weights as printed: the unconstrained loop has a
    pair at s = +0.112 +/- 0.476j (measured independently in the issue; the README's account rests on it)."""
    review = mpc_point_review(MpcAutopilot(PARAMS, load_preset("seed")), "vertical", 2.0, 0.1)
    assert not review["stable"] and review["spectral_radius"] > 1.0
    pair = sorted(review["unstable_poles_s"])
    assert len(pair) == 2
    np.testing.assert_allclose(pair, [[0.1117, -0.4761], [0.1117, 0.4761]], atol=5e-4)
    assert review["hessian_positive_definite"]  # the QP is well posed: the instability is the tuning's


def test_the_tuned_preset_is_stable_and_offset_free_unconstrained():
    review = mpc_point_review(MpcAutopilot(PARAMS, load_preset("tuned")), "vertical", 2.0, 0.1)
    assert review["stable"] and review["spectral_radius"] < 0.95  # measured 0.9198
    assert abs(review["steady_state_offset_reference"]) < 1e-9
    assert review["constraint_conflicts"] == []
    assert review["margins"]["input"]["disk_margin_simultaneous"] > 0.3  # measured 0.398 with the fin lag


def test_the_linear_law_is_the_qp_solution_when_nothing_is_active():
    """Off its constraints the MPC's applied input equals the linear law's (computed here from the
    QP's matrices): the review analyses the controller that flies."""
    from infante_control.mpc.linear_mpc import LinearMpc

    autopilot = MpcAutopilot(PARAMS, load_preset("tuned"))
    model = autopilot._vertical_model(2.0)
    settings = autopilot.preset.vertical
    mpc = LinearMpc(model, settings)
    law = mpc_linear_law(mpc)
    y = np.array([0.05, -0.004, 0.001])  # small: every constraint inactive
    result = mpc.step(y, np.zeros(3))
    sx, sy, sr, srr, su = law.slices
    w = np.zeros(law.F.shape[1])
    w[sy] = y
    # the first step starts the estimate at the measurement, as step() does
    w[sx] = np.concatenate([np.linalg.pinv(model.C_meas) @ y, np.zeros(mpc.nd)])
    np.testing.assert_allclose(result.u, law.F @ w, atol=5e-3)  # OSQP's tolerance (eps 1e-3)


def test_review_script_writes_the_json_and_html_with_the_headline_keys(tmp_path):
    out_json, out_html = tmp_path / "review.json", tmp_path / "review.html"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "review_design.py"), "--json", str(out_json),
                           "--html", str(out_html), "--grid-step", "0.25", "--quick"], capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out_json.read_text())
    assert doc["all_checks_hold"] and not doc["failed_checks"] and len(doc["checks"]) == 15
    assert "all 15 checks hold" in proc.stdout
    for key in ("gs_gain_variation_rel", "gs_spectral_radius_max", "gs_disk_margin_input_min", "lpv_rate_bound_mps2",
                "mpc_seed_unconstrained_poles", "mpc_seed_stable"):
        assert key in doc, key
    assert doc["mpc_seed_stable"] is False and doc["gs_spectral_radius_max"] < 1.0
    assert doc["gs_disk_margin_input_min"] >= 0.5 and doc["gs_gain_variation_rel"] > 0.3
    assert set(doc["mpc"]) == {"seed", "tuned"}
    html = out_html.read_text()
    assert html.count("<img") >= 4 and "data:image/png;base64," in html


@pytest.mark.parametrize("args, needle", [(["--grid-step", "0"], "--grid-step"),
                                           (["--json", "/nonexistent/dir/r.json"], "--json"),
                                           (["--presets", "fast"], "'fast'"),
                                           (["--bank", "/nonexistent.json"], "--bank")])
def test_review_script_bad_arguments_are_one_line_errors(args, needle):
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "review_design.py"), *args], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_check_that_fails_is_flagged_in_the_html_and_on_stderr_and_exits_4(capsys, monkeypatch):
    """The review's verdict is its checks: one that fails (here the depth loop's slowest mode, 27.6 s as
    the first two-integrator bank had it) is in ``failed_checks``, a red FAILS row in the HTML, printed
    on stderr, and the exit status is 4; the same document with the mode at 4.35 s passes every check."""
    import importlib.util

    from infante_control.design.review import checks

    monkeypatch.syspath_prepend(str(REPO / "scripts"))  # the script's own imports (_early, _common)
    spec = importlib.util.spec_from_file_location("review_design", REPO / "scripts" / "review_design.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)

    def document(tau_s: float) -> dict:
        loop = {"spectral_radius_max": 0.99, "sampled_disk_margin_input_min": 0.7, "slowest_time_constant_s": tau_s,
                "lpv": {"certified": False, "rate_bound_mps2": 0.0},
                "lpv_discrete": {"certified": True, "fine_grid_worst_eigenvalue": -0.1, "rate_bound_mps2": 1.0,
                                 "required_rate_mps2": 0.75, "covers_required": True},
                "periodic_speed": {"slowest_unstable": {"rate_mps2": 15.0}}}
        doc = {"gs": {"vertical": loop}, "mpc": {"tuned": {"stable_all_speeds": True}}}
        doc["checks"] = checks(doc)
        doc["failed_checks"] = [c["check"] for c in doc["checks"] if not c["holds"]]
        doc["all_checks_hold"] = not doc["failed_checks"]
        return doc

    slow = document(27.6)
    assert slow["failed_checks"] == ["gs.vertical.slowest_time_constant"]
    assert script.verdict(slow) == 4
    assert "check gs.vertical.slowest_time_constant FAILS: 27.6" in capsys.readouterr().err
    rows = script.checks_rows(slow)
    failing = [r for r in rows if "slowest_time_constant" in r][0]
    assert "FAILS" in failing and "#f8c8c8" in failing
    assert all("holds" in r for r in rows if r is not failing)
    fast = document(4.35)
    assert fast["all_checks_hold"] and script.verdict(fast) == 0
    # a counter-example at or below the certified rate would make the bound a wrong proof
    wrong = document(4.35)
    wrong["gs"]["vertical"]["periodic_speed"]["slowest_unstable"] = {"rate_mps2": 0.9}
    assert "gs.vertical.no_counterexample_below_bound" in [c["check"] for c in checks(wrong) if not c["holds"]]
