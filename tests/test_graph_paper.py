"""The paper scenario as a real node graph (four processes, isolated domain), 30 s of sim time,
checked from the recorded bag with rosbags (not with the project's own analysis code)."""

import numpy as np
import pytest
from graph_harness import read_bag, series, stamp, start_graph, wait_for_exit

from uvms_ros_common.topics import PROJECT_TOPICS, absolute

DURATION_S = 30.0
# OSQP returns slack values of the order of 1e-40 when a row is inactive; anything below this is
# a zero slack (the same threshold the analysis uses), anything above is a relaxed CBF row.
SLACK_ZERO = 1e-9


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    from uvms_bringup.domain import exclusive_domain, isolated_env

    workdir = tmp_path_factory.mktemp("paper_graph")
    with exclusive_domain() as domain:
        graph, bag = start_graph(isolated_env(domain), workdir, "paper", DURATION_S)
        try:
            sim_code = wait_for_exit(graph, "simulator", timeout=DURATION_S * 3 + 60)
        finally:
            codes = graph.stop_all()
    assert sim_code == 0, f"simulator did not finish cleanly (exit {sim_code}); logs in {workdir}"
    return workdir, bag, codes, read_bag(bag)


def test_every_node_exits_cleanly(paper_run):
    _, _, codes, _ = paper_run
    assert codes == {"recorder": 0, "kinematic_cbf": 0, "dynamic_cbf": 0, "simulator": 0}


def test_bag_holds_every_project_topic(paper_run):
    _, _, _, topics = paper_run
    names = {absolute(t) for t in PROJECT_TOPICS}  # the default namespace: /uvms/..., /clock, /diagnostics
    assert names <= set(topics), names - set(topics)
    for topic in names:
        assert len(topics[topic]) > 0, topic


def test_tau_rate_is_100_hz_without_gaps(paper_run):
    _, _, _, topics = paper_run
    t = series(topics["/uvms/tau"], lambda m: stamp(m.header.stamp))
    assert np.all(np.diff(t) > 0), "tau stamps must increase"
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert abs(rate - 100.0) / 100.0 < 0.02, f"tau rate {rate:.2f} Hz"
    assert np.max(np.diff(t)) <= 0.050, f"largest tau gap {np.max(np.diff(t)) * 1e3:.1f} ms"
    status = [m for _, m in topics["/uvms/sim_status"]]
    assert status[-1].lockstep and status[-1].lockstep_timeouts == 0  # every period ran with its own tau
    assert t[-1] - t[0] > DURATION_S - 1.0


def test_contact_kept_and_true_force_within_limits(paper_run):
    _, _, _, topics = paper_run
    contact = topics["/uvms/contact_true"]
    f = series(contact, lambda m: m.f)
    in_contact = series(contact, lambda m: m.in_contact)
    assert np.all(in_contact == 1.0), "contact lost"
    assert f.min() >= 0.2 and f.max() <= 1.8, (f.min(), f.max())
    # the paper's refined band f_d - Mlo_f < f < f_d + Mhi_f (paper eq. (11) for e_f)
    assert f.min() > 1.0 - 0.7 and f.max() < 1.0 + 0.5


def test_every_error_within_its_bounds_and_no_slack(paper_run):
    _, _, _, topics = paper_run
    status = [m for _, m in topics["/uvms/controller_status"]]
    used = [m for m in status if m.qp_ok and m.inputs_ok]
    assert len(used) > 0.95 * len(status), f"{len(status) - len(used)} cycles not ok"
    # position and orientation errors (from the noise-free state) as the controller computed them
    e = np.array([m.e for m in used])[:, 1:]
    lo = np.array([m.e_lower for m in used])[:, 1:]
    hi = np.array([m.e_upper for m in used])[:, 1:]
    assert np.all(e > -lo) and np.all(e < hi), "an error left its bounds"
    # force error from the ground truth (the status' e_f carries the 5 % F/T noise)
    e_f = series(topics["/uvms/contact_true"], lambda m: m.f) - 1.0
    assert np.all(e_f > -0.7) and np.all(e_f < 0.5), (e_f.min(), e_f.max())
    slack = np.array([m.slack for m in used])
    assert np.all(slack <= SLACK_ZERO), f"slack max {slack.max()}"
    xi = np.array([m.xi for m in used])
    assert np.max(np.abs(xi)) < 1.0


def _stamp_ns(s):
    return s.sec * 1_000_000_000 + s.nanosec


def test_analysis_of_the_recorded_run_matches_an_independent_computation(paper_run):
    """`analyze` on the real bag: each report value recomputed here from the raw messages."""
    import json
    import subprocess
    import sys

    workdir, bag, _, topics = paper_run
    out = workdir / "analysis"
    run = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.analyze", str(bag), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    rep = json.loads((out / "report.json").read_text())
    for name in (
        "fig2_force.png",
        "fig3_errors.png",
        "fig4_velocity_errors.png",
        "barriers.png",
        "qp_solve_time_hist.png",
        "tau_period_hist.png",
    ):
        assert (out / name).stat().st_size > 10_000, name

    contact = [m for _, m in topics["/uvms/contact_true"]]
    cs = [m for _, m in topics["/uvms/controller_status"]]
    ks = [m for _, m in topics["/uvms/kinematic_status"]]
    tau = topics["/uvms/tau"]
    f = [m.f for m in contact]
    assert rep["force_min_N"] == min(f) and rep["force_max_N"] == max(f)
    assert rep["contact_lost"] is (not all(m.in_contact for m in contact))
    ratios = [(x - 1.0) / 0.5 if x >= 1.0 else (1.0 - x) / 0.7 for x in f]  # true e_f, f_d = 1 N
    for m in cs + ks:
        for e, lo, hi in list(zip(m.e, m.e_lower, m.e_upper))[1:]:
            ratios.append(e / hi if e >= 0 else -e / lo)
    assert rep["max_error_ratio"] == pytest.approx(max(ratios), rel=1e-12)
    assert rep["min_barrier_measured"] == pytest.approx(min(b for m in cs + ks for b in m.b), rel=1e-12)
    b_true = [(x - 1.0 + 0.7) * (0.5 - (x - 1.0)) for x in f]  # paper eq. (15) on the true e_f
    b_true += [b for m in cs + ks for b in list(m.b)[1:]]
    assert rep["min_barrier"] == pytest.approx(min(b_true), rel=1e-12)
    xi = [abs(v) for m in cs for v in m.xi if np.isfinite(v)]
    assert rep["max_xi"] == pytest.approx(max(xi), rel=1e-12)
    assert rep["qp_solves"] == len(cs)
    assert rep["qp_infeasible"] == sum(1 for m in cs if not m.qp_ok)
    slack = [abs(v) for m in cs for v in m.slack if np.isfinite(v)]
    assert rep["slack_max"] == pytest.approx(max(slack), rel=1e-12, abs=1e-300)
    solve_us = sorted(m.solve_time * 1e6 for m in cs)
    assert rep["qp_solve_us_p50"] == pytest.approx(np.median(solve_us), rel=1e-9)
    t_ns = [_stamp_ns(m.header.stamp) for _, m in tau]
    periods_ms = [(b - a) * 1e-6 for a, b in zip(t_ns, t_ns[1:])]
    assert rep["tau_rate_hz"] == pytest.approx((len(t_ns) - 1) / ((t_ns[-1] - t_ns[0]) * 1e-9))
    assert rep["tau_max_gap_ms"] == pytest.approx(max(periods_ms))
    # end-to-end latency: tau log time minus the log time of the wrench sample it was computed from
    wrench_log = {}
    for log_ns, m in topics["/uvms/wrench"]:
        wrench_log.setdefault(_stamp_ns(m.header.stamp), log_ns)
    lat = [
        (log_ns - wrench_log[_stamp_ns(m.source_stamp)]) * 1e-6
        for log_ns, m in tau
        if _stamp_ns(m.source_stamp) in wrench_log
    ]
    assert len(lat) > 0.95 * len(tau)
    assert rep["e2e_latency_log_ms_p50"] == pytest.approx(np.median(lat), rel=1e-9)
    # the controller's own latency (wrench publication -> tau publication, one system clock): every cycle
    # has one, none is negative, and the report's median is theirs
    e2e = np.array([m.e2e_latency for _, m in topics["/uvms/controller_status"]])
    assert np.all(np.isfinite(e2e)) and np.all(e2e >= 0.0), (
        np.nanmin(e2e),
        np.count_nonzero(~np.isfinite(e2e)),
    )
    assert rep["e2e_latency_ms_p50"] == pytest.approx(np.median(e2e) * 1e3, rel=1e-9)
    expected_safe = (
        not rep["contact_lost"]
        and 0.2 <= min(f)
        and max(f) <= 1.8
        and max(ratios) < 1
        and max(xi) < 1
        and rep["min_barrier"] >= 0
        and max(slack) <= SLACK_ZERO
        and rep["qp_infeasible"] == 0
    )
    assert rep["safe"] is expected_safe


def test_regress_on_the_unchanged_controller_reproduces_the_recording(paper_run):
    import json
    import subprocess
    import sys

    workdir, bag, _, _ = paper_run
    out = workdir / "regress.json"
    run = subprocess.run(
        [sys.executable, "-m", "uvms_analysis.regress", str(bag), "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    result = json.loads(out.read_text())
    assert run.returncode == 0, run.stdout + run.stderr
    assert result["warnings"] == []  # recorded from each node's first cycle, gap-free
    assert result["tau"]["skipped"] == 0 and result["zeta_r"]["skipped"] == 0
    assert result["tau"]["max_abs_diff"] <= 1e-6
    assert result["zeta_r"]["max_abs_diff"] <= 1e-9
