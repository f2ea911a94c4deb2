"""Faults in a running node graph (real processes, isolated domain): a controller that dies, and
malformed messages on every input. Checked from the recorded bag and the nodes' exit codes."""

import signal
import subprocess
import sys
import time

import numpy as np
from graph_harness import (
    diagnostics_of,
    key_values,
    log_text,
    read_bag,
    series,
    stamp,
    start_graph,
    wait_for_exit,
    wait_for_log,
    wait_for_sim_time,
)
from testenv import REPO_ROOT

from uvms_bringup.domain import exclusive_domain, isolated_env
from uvms_ros_common.diagnostic_levels import Level

TAU_TIMEOUT_S = 0.1
PERIOD_S = 0.01  # the paper scenario's control period
STATUS_PERIOD_S = 0.1  # SimStatus at 10 Hz
KILL_AT_S = 2.5  # sim s: the torque node is killed once the run's own clock has passed this
ERROR, WARN = Level.ERROR, Level.WARN  # rosbags reads the level byte as an int


def test_killed_torque_node_triggers_safe_command_and_bag_stays_readable(tmp_path):
    duration = 8.0
    with exclusive_domain() as domain:
        env = isolated_env(domain)
        graph, bag = start_graph(
            env, tmp_path, "paper", duration, sim_params=[f"tau_timeout:={TAU_TIMEOUT_S}"]
        )
        try:
            assert wait_for_log(tmp_path, "simulator", "valid tau received", 60.0)
            t_seen = wait_for_sim_time(env, KILL_AT_S, 120.0)
            assert t_seen is not None, f"sim time never reached {KILL_AT_S} s; logs in {tmp_path}"
            killed_ns = time.time_ns()
            graph.procs["dynamic_cbf"][0].send_signal(signal.SIGKILL)  # a crash, not a clean stop
            sim_code = wait_for_exit(graph, "simulator", 60.0)
        finally:
            codes = graph.stop_all()
    assert sim_code == 0
    assert codes["recorder"] == 0 and codes["kinematic_cbf"] == 0
    assert codes["dynamic_cbf"] == -signal.SIGKILL
    topics = read_bag(bag)  # readable: metadata and summary were written
    t_last_tau = series(topics["/uvms/tau"], lambda m: stamp(m.header.stamp)).max()
    status = [m for _, m in topics["/uvms/sim_status"]]
    t_status = np.array([stamp(m.header.stamp) for m in status])
    # The window comes from the run's own stamps. Lockstep: a /clock of t_seen means every period before it
    # ran with its tau, so tau flowed until at least t_seen - one period, and the kill came after that.
    assert t_last_tau >= t_seen - PERIOD_S - 1e-9, (t_last_tau, t_seen)
    # The run went on long enough after the last tau to show the timeout and the safe command in at least
    # five statuses (paced at real time, sim time runs no faster than the wall clock, so the 5.5 s of sim
    # left after KILL_AT_S take at least 5.5 s of wall, more than the kill takes once t_seen was seen).
    assert t_last_tau + TAU_TIMEOUT_S + 0.05 + 5 * STATUS_PERIOD_S < t_status[-1], (t_last_tau, t_status[-1])
    active = np.array([m.safe_command_active for m in status])
    running = (t_status > 0.5) & (t_status < t_last_tau - 0.05)
    assert not active[running].any(), "safe command while tau was flowing"
    after = t_status > t_last_tau + TAU_TIMEOUT_S + 0.05
    assert after.sum() >= 5 and active[after].all(), "safe command not applied after the timeout"
    efforts = [(stamp(m.header.stamp), list(m.effort)) for _, m in topics["/uvms/joint_states"]]
    late = [e for t, e in efforts if t > t_last_tau + TAU_TIMEOUT_S + 0.05]
    assert late and all(e == [0.0, 0.0, 0.0, 0.0] for e in late), "joint efforts not zeroed"
    assert "applying safe command" in log_text(tmp_path, "simulator")
    assert status[-1].lockstep and status[-1].lockstep_timeouts >= 1  # the missing tau was flagged
    # /diagnostics: the simulator's safe command is an ERROR, never before the kill
    sim_diag = diagnostics_of(topics["/diagnostics"], "/uvms/simulator")
    assert sim_diag and not any(s.level == ERROR for t, s in sim_diag if t < killed_ns)
    safe = [s for t, s in sim_diag if t > killed_ns and key_values(s)["safe_command_active"] == "true"]
    assert safe and all(s.level == ERROR and s.message.startswith("safe_command") for s in safe)


def test_malformed_inputs_are_rejected_and_never_used(tmp_path):
    injector = REPO_ROOT / "tests" / "helpers" / "inject_bad.py"
    with exclusive_domain() as domain:
        env = isolated_env(domain)
        inj = subprocess.Popen(
            [sys.executable, str(injector), "3.0"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # the graph starts once the injector's imports are done (its start-up costs no CPU during the run)
        assert inj.stdout.readline().strip() == "ready", inj.stderr.read()
        graph, bag = start_graph(env, tmp_path, "paper", duration=8.0)
        try:
            out, err = inj.communicate(timeout=120)
            assert inj.returncode == 0, err
            sim_code = wait_for_exit(graph, "simulator", 60.0)
        finally:
            codes = graph.stop_all()
    assert sim_code == 0
    assert codes == {"recorder": 0, "kinematic_cbf": 0, "dynamic_cbf": 0, "simulator": 0}, codes
    for name in ("simulator", "kinematic_cbf", "dynamic_cbf"):
        assert "Traceback" not in log_text(tmp_path, name), name
    assert "rejected /uvms/tau" in log_text(tmp_path, "simulator")
    assert "rejected input" in log_text(tmp_path, "kinematic_cbf")
    assert "rejected /uvms/zeta_r" in log_text(tmp_path, "dynamic_cbf")

    topics = read_bag(bag)
    injected = [m for _, m in topics["/uvms/tau"] if m.header.frame_id == "injected"]
    assert len(injected) > 0, "the injected messages did not reach the bag"
    own = [m for _, m in topics["/uvms/tau"] if m.header.frame_id != "injected"]
    tau = np.array([list(m.tau) for m in own])
    assert tau.shape[1] == 10 and np.all(np.isfinite(tau)), "a non-finite tau was published"
    t = np.array([stamp(m.header.stamp) for m in own])
    # tau kept flowing while the graph was flooded: never as long as the simulator's timeout
    assert np.max(np.diff(t)) < TAU_TIMEOUT_S, "tau stream interrupted"
    status = [m for _, m in topics["/uvms/sim_status"]]
    assert status[-1].rejected_tau > 0
    # no rejected sample displaced a valid one: every lockstep period got its tau (a lost input stalled the
    # graph for lockstep_timeout, 5 s here, when the controllers' lockstep inputs kept only one sample)
    assert status[-1].lockstep_timeouts == 0
    assert not any(m.safe_command_active for m in status if stamp(m.header.stamp) > 1.0)
    # the plant kept following the controller: contact and force limits held throughout
    f = series(topics["/uvms/contact_true"], lambda m: m.f)
    assert np.all(series(topics["/uvms/contact_true"], lambda m: m.in_contact) == 1.0)
    assert f.min() >= 0.2 and f.max() <= 1.8
    ctrl = [m for _, m in topics["/uvms/controller_status"]]
    assert all(np.all(np.isfinite(list(m.xi))) for m in ctrl if m.qp_ok)
    # the rejections are visible in both controllers' statuses
    kin = [m for _, m in topics["/uvms/kinematic_status"]]
    assert ctrl[-1].rejected_inputs > 0 and kin[-1].rejected_inputs > 0
    assert ctrl[0].rejected_inputs == 0 and kin[0].rejected_inputs == 0
    # ... and on /diagnostics: each node's windows with rejections count them and are never OK; a window
    # with nothing else wrong is a WARN (a lockstep period whose state an injected sample displaced from the
    # depth-1 input queue stalls the graph for lockstep_timeout: those windows are also inputs_stopped)
    for node in ("simulator", "kinematic_cbf", "dynamic_cbf"):
        flagged = [
            s
            for _, s in diagnostics_of(topics["/diagnostics"], f"/uvms/{node}")
            if int(key_values(s)["rejected_in_window"]) > 0
        ]
        assert flagged and all(s.level >= WARN for s in flagged), node
        assert any(s.level == WARN for s in flagged), (node, [s.message for s in flagged])


def test_every_node_exits_cleanly_on_sigterm_and_the_bag_is_closed(tmp_path):
    with exclusive_domain() as domain:
        env = isolated_env(domain)
        graph, bag = start_graph(env, tmp_path, "paper", duration=0.0)  # runs on
        try:
            assert wait_for_log(tmp_path, "simulator", "valid tau received", 60.0)
            t_seen = wait_for_sim_time(env, 1.5, 120.0)  # the run's own clock, not a wall interval
            assert t_seen is not None, f"sim time never reached 1.5 s; logs in {tmp_path}"
            for name in ("simulator", "dynamic_cbf", "kinematic_cbf", "recorder"):
                graph.procs[name][0].send_signal(signal.SIGTERM)
            codes = {name: wait_for_exit(graph, name, 20.0) for name in graph.procs}
        finally:
            graph.stop_all()
    assert codes == {"recorder": 0, "kinematic_cbf": 0, "dynamic_cbf": 0, "simulator": 0}, codes
    for name in codes:
        assert "Traceback" not in log_text(tmp_path, name), name
    assert "closed" in log_text(tmp_path, "recorder")
    topics = read_bag(bag)
    t_tau = series(topics["/uvms/tau"], lambda m: stamp(m.header.stamp))
    # the bag is complete up to the stop: lockstep, so every period up to the clock seen had its tau
    assert t_tau.max() >= t_seen - PERIOD_S - 1e-9, (t_tau.max(), t_seen)
    assert len(t_tau) >= round((t_seen - t_tau.min()) / PERIOD_S) > 100, (len(t_tau), t_tau.min(), t_seen)
