"""The `headless` executable (uvms_headless.cli) and its report (uvms_headless.report): a closed-loop run
without DDS, judged and reported exactly as `analyze` judges and reports a bag.

Runs are short (paper 3 s, paper_hard 20 s) and in-process (main(argv) returns the exit code); one
subprocess checks --help and the one-line error of the real executable's module.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from synthetic_bag import write_synthetic_bag

from uvms_analysis import analyze, plots
from uvms_headless import cli as headless_cli
from uvms_headless.loop import run_headless
from uvms_headless.report import headless_report
from uvms_scenario.scenario import load_scenario

# What a headless run does not have (no DDS, no bag): null in its report.json, set in a bag's.
GRAPH_ONLY = {
    "bag",
    "namespace",
    "duration_wall_s",
    "tau_rate_hz_wall",
    "tau_period_ms_p50_wall",
    "tau_period_ms_p99_wall",
    "tau_max_gap_ms_wall",
    "e2e_latency_ms_p50",
    "e2e_latency_ms_p99",
    "e2e_latency_ms_max",
    "e2e_latency_ms_min",
    "e2e_latency_log_ms_p50",
    "e2e_latency_log_ms_p99",
    "e2e_latency_log_ms_max",
    "e2e_latency_matched",
    "e2e_latency_unmatched",
    "torque_compute_ms_p50",
    "torque_compute_ms_p99",
    "message_counts",
    # the plant's reports of what acted (uvms_msgs/AppliedCommand): the synchronous loop has none
    "actuation_delay_ms_p50",
    "actuation_delay_ms_p99",
    "actuation_delay_ms_max",
    "commands_not_applied",
    "late_applications",
    "late_unflagged",
}
OFF = ["--switch", "kinematic_cbf=false", "--switch", "velocity_cbf=false", "--switch", "energy_cbf=false"]


def _report(out):
    return json.loads((Path(out) / "report.json").read_text())


@pytest.fixture(scope="module")
def paper_3s(tmp_path_factory):
    out = tmp_path_factory.mktemp("headless") / "paper_3s"
    rc = headless_cli.main(["paper", "--duration", "3", "--out", str(out), "--quiet"])
    return rc, out


@pytest.fixture(scope="module")
def bag_report_keys(tmp_path_factory):
    """Keys (and per-coordinate keys) of the report analyze writes for a synthetic bag."""
    bag = tmp_path_factory.mktemp("bag") / "synthetic"
    write_synthetic_bag(bag)
    assert analyze.main([str(bag), "--no-plots", "--quiet"]) == 0
    return _report(bag)


def test_report_has_analyze_keys_graph_only_null(paper_3s, bag_report_keys):
    rc, out = paper_3s
    assert rc == 0
    rep = _report(out)
    bag_rep = bag_report_keys
    assert set(rep) == set(bag_rep), set(rep) ^ set(bag_rep)
    assert set(rep["max_error_ratio_per_coord"]) == set(bag_rep["max_error_ratio_per_coord"])
    # exactly the graph-only keys are null, and they are not null for a bag (so null means "headless")
    assert {k for k, v in rep.items() if v is None} == GRAPH_ONLY
    assert all(bag_rep[k] is not None for k in GRAPH_ONLY), bag_rep
    assert rep["safe"] is True and rep["unsafe_reasons"] == []
    assert rep["scenario"] == "paper"
    assert rep["duration_s"] == pytest.approx(3.0, abs=1e-12)
    assert rep["qp_solves"] == 300 and rep["tau_rate_hz"] == pytest.approx(100.0)
    assert rep["tau_max_gap_ms"] == pytest.approx(10.0)
    assert rep["f_d_N"] == rep["f_d_min_N"] == rep["f_d_max_N"] == 1.0
    assert any("headless" in w for w in rep["warnings"])
    for fig in plots.FIGURES:
        assert (out / fig).stat().st_size > 1000, fig
    assert load_scenario(str(out / "scenario.yaml")).duration == 3.0
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".uvms-analysis-")]


def test_report_matches_time_series_summary(paper_3s):
    """Same core, deterministic (seeded noise): the report's values equal the TimeSeries summary."""
    _, out = paper_3s
    rep = _report(out)
    ts = run_headless(load_scenario("paper"), duration=3.0)
    s = ts.summary()
    assert rep["force_min_N"] == pytest.approx(s["f_min"], abs=1e-12)
    assert rep["force_max_N"] == pytest.approx(s["f_max"], abs=1e-12)
    # The report judges e_f at every plant step (1 kHz) and the summary at the controller ticks, so in
    # general report >= summary; on this run the largest ratio is e_f(0), a tick, so they are equal.
    assert rep["max_error_ratio"] == pytest.approx(s["max_error_ratio"], abs=1e-12)
    assert rep["max_xi"] == pytest.approx(s["max_abs_xi"], abs=1e-12)
    assert rep["qp_solves"] == len(ts.t) and rep["qp_infeasible"] == s["n_not_ok"]


def test_ablation_is_unsafe_exit_3(tmp_path):
    """paper_hard with all three CBF layers off leaves the e_y bound (the verdict can fail); with them on
    the same run is SAFE."""
    off, on = tmp_path / "off", tmp_path / "on"
    assert headless_cli.main(["paper_hard", "--duration", "20", *OFF, "--out", str(off), "--quiet"]) == 3
    rep = _report(off)
    assert rep["safe"] is False
    assert any("max_error_ratio" in r for r in rep["unsafe_reasons"]), rep["unsafe_reasons"]
    assert rep["max_error_ratio_per_coord"]["y"] > 1.2  # measured 1.53
    assert rep["min_barrier"] < 0
    assert (
        headless_cli.main(["paper_hard", "--duration", "20", "--out", str(on), "--quiet", "--no-plots"]) == 0
    )
    assert _report(on)["safe"] is True


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["no_such_scenario"], "no_such_scenario"),
        (["paper", "--set", "contact.kk=5"], "contact.kk"),
        (["paper", "--set", "contact.k=-1"], "contact.k"),
        (["paper", "--switch", "kinematic=false"], "kinematic"),
        (["paper", "--switch", "energy_cbf=maybe"], "energy_cbf"),
        (["paper", "--set", "contact.k"], "KEY=VALUE"),
        (["paper", "--set", "duration.x=1"], "duration"),
        (["paper", "--set", "trajectory.amplitude=[0.05"], "YAML"),
        (["paper", "--duration", "-1"], "duration"),
        (["paper", "--duration", "abc"], "duration"),
        (["paper", "--bogus"], "--bogus"),
        ([], "SCENARIO"),
    ],
)
def test_bad_input_exit_2_one_line(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert headless_cli.main([*argv, "--out", str(out)] if argv else argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("headless: error: "), cap.err
    assert needle in lines[0] and "Traceback" not in cap.err
    assert not out.exists()


def test_set_changes_the_run_and_scenario_yaml_repeats_it(paper_3s, tmp_path):
    _, base = paper_3s
    out = tmp_path / "k350"
    # k = 350: the robust profile's initial force is certified up to k_range's top end 360 (not at it)
    sets = ["contact.k=350", "force.f_min=0.25", "trajectory.amplitude=[0.04,0.02]"]
    argv = ["paper", "--duration", "3", *(x for kv in sets for x in ("--set", kv))]
    assert headless_cli.main([*argv, "--out", str(out), "--quiet", "--no-plots"]) == 0
    sc = load_scenario(str(out / "scenario.yaml"))
    assert sc.contact.k == 350.0 and list(sc.trajectory.amplitude) == [0.04, 0.02] and sc.duration == 3.0
    raw = yaml.safe_load((out / "scenario.yaml").read_text())
    assert raw["contact"]["k"] == 350.0 and raw["force"]["f_min"] == 0.25
    rep, rep_base = _report(out), _report(base)
    assert rep["f_min_N"] == 0.25 and rep_base["f_min_N"] == 0.2  # the limit the verdict uses
    # stiffer wall (k = 350 instead of 300 N/m^2): the force rises faster
    assert rep["force_max_N"] - rep_base["force_max_N"] > 0.01
    # the written scenario repeats the run exactly (same core, seeded noise)
    again = tmp_path / "again"
    assert headless_cli.main([str(out / "scenario.yaml"), "--out", str(again), "--quiet", "--no-plots"]) == 0
    rep2 = _report(again)
    for k in ("force_min_N", "force_max_N", "max_error_ratio", "max_xi", "min_barrier", "duration_s"):
        assert rep2[k] == rep[k], k


def test_time_varying_f_d_headless():
    """With an f_d(t) profile the headless report judges f_true(t) - f_d(t) at every plant step, f_d
    evaluated at the stamps k * dt (the run's time origin is the scenario's t = 0): the f_d the controller
    used (kinematic status f_desired) equals the analysis's f_d at the same stamps."""
    sine = {"type": "sine", "mean": 1.0, "amplitude": 0.05, "omega": 1.5, "phase": 0.0}
    sc = load_scenario("paper").with_overrides({"force.f_d": sine, "duration": 2.0})
    ts = run_headless(sc)
    arrays, params, rep = headless_report(ts, sc)
    ks = arrays.kinematic
    f_d_ks = params.desired_force_at(ks.stamp_ns)
    assert np.max(np.abs(f_d_ks - ks.f_desired)) < 1e-12
    f_d = 1.0 + 0.05 * np.sin(1.5 * ts.t_phys)  # the profile, written out
    e_f = ts.f_phys - f_d
    r_f = np.where(e_f >= 0, e_f / sc.M_hi[0], -e_f / sc.M_lo[0])
    assert rep["max_error_ratio_per_coord"]["f"] == pytest.approx(np.max(r_f), abs=1e-12)
    assert rep["f_d_N"] == pytest.approx(1.0, abs=1e-15)
    assert rep["f_d_min_N"] == pytest.approx(np.min(f_d), abs=1e-12)
    assert rep["f_d_max_N"] == pytest.approx(np.max(f_d), abs=1e-12)
    assert rep["f_d_max_N"] > 1.04  # the profile is really time-varying over the 2 s


def test_progress_callback_only_observes():
    sc = load_scenario("paper")
    calls = []
    ts_p = run_headless(
        sc, duration=0.5, progress=lambda t, t_end: calls.append((t, t_end)), progress_every=100
    )
    ts = run_headless(sc, duration=0.5)
    assert [t for t, _ in calls] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4], abs=1e-12)
    assert all(t_end == pytest.approx(0.5) for _, t_end in calls)
    assert np.array_equal(ts_p.f_phys, ts.f_phys) and np.array_equal(ts_p.tau, ts.tau)


def test_input_problems_are_the_nodes():
    """inputs_ok of the headless arrays is the node's ControllerStatus.inputs_ok: one definition of the
    statuses that make it false (uvms_cbf_control.status.INPUT_PROBLEMS), which the node uses too."""
    from uvms_cbf_control import dynamic_cbf_node, status

    assert dynamic_cbf_node.INPUT_PROBLEMS is status.INPUT_PROBLEMS
    assert set(status.INPUT_PROBLEMS) == {
        status.ControlStatus.STALE_STATE,
        status.ControlStatus.STALE_REFERENCE,
        status.ControlStatus.NONFINITE_INPUT,
    }


def test_cli_help_and_module_error():
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "uvms_headless.cli"]
    r = subprocess.run([*cmd, "--help"], capture_output=True, text=True, env=env)
    assert (
        r.returncode == 0 and "exit codes" in r.stdout and "examples" in r.stdout and "--switch" in r.stdout
    )
    r = subprocess.run([*cmd, "no_such_scenario"], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and r.stderr.startswith("headless: error: ") and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
