"""/diagnostics of a running graph (real processes, isolated domain), checked from the bag (the recorder
records /diagnostics): a QP that cannot be solved (OSQP capped at one iteration) is an ERROR of the
torque node, and a simulator stopped for a while (SIGSTOP: its publishers fall silent) is an ERROR of
the controllers (inputs stopped) and a WARN of the recorder, until it runs again. The killed-node and
malformed-input tests of test_graph_faults check the simulator's safe command and the rejected inputs."""

import signal
import time

from graph_harness import diagnostics_of, key_values, read_bag, start_graph, wait_for_exit, wait_for_log

from uvms_bringup.domain import exclusive_domain, isolated_env
from uvms_bringup.run_graph import write_scenario
from uvms_ros_common.diagnostic_levels import Level
from uvms_scenario.scenario import load_scenario

ERROR, WARN, OK = Level.ERROR, Level.WARN, Level.OK  # rosbags reads the level byte as an int
STOP_S = 3.5  # wall s the simulator is stopped: at least two full diagnostics windows


def test_qp_failure_and_stopped_inputs_are_reported_on_diagnostics(tmp_path):
    scenario = load_scenario("paper").with_overrides({"dynamic.osqp.max_iter": 1})
    scenario_file = write_scenario(scenario, tmp_path, "--set dynamic.osqp.max_iter=1")
    with exclusive_domain() as domain:
        graph, bag = start_graph(
            isolated_env(domain),
            tmp_path,
            duration=6.0,
            scenario_file=scenario_file,
            sim_params=["real_time_factor:=1.0"],
        )
        try:
            assert wait_for_log(tmp_path, "simulator", "valid tau received", 60.0)
            time.sleep(2.5)
            simulator = graph.procs["simulator"][0]
            stopped_ns = time.time_ns()
            simulator.send_signal(signal.SIGSTOP)
            time.sleep(STOP_S)
            resumed_ns = time.time_ns()
            simulator.send_signal(signal.SIGCONT)
            sim_code = wait_for_exit(graph, "simulator", 60.0)
            time.sleep(1.5)  # one more diagnostics window of the controllers after the run
        finally:
            codes = graph.stop_all()
    assert sim_code == 0 and codes["recorder"] == 0, codes
    diagnostics = read_bag(bag)["/diagnostics"]

    # the torque node: every QP fails -> ERROR, the failed cycles counted, the fallback reported; the
    # cycles that run no QP are DELAYED (the start, before the first measured delay, and any late cycle:
    # derivation note D32)
    dynamic = diagnostics_of(diagnostics, "/uvms/dynamic_cbf")
    running = [s for t, s in dynamic if t < stopped_ns and int(key_values(s)["cycles_in_window"]) > 0]
    assert running, "no diagnostics of the torque node while it computed"
    for status in running:
        values = key_values(status)
        assert status.level == ERROR and status.message.startswith("qp_failed"), status
        failed, delayed = int(values["status_qp_failed"]), int(values["status_delayed"])
        assert failed > 0 and failed + delayed == int(values["cycles_in_window"]), values
        assert values["status_ok"] == "0"

    # the kinematic node: OK while its inputs flow, ERROR (no cycle) while the simulator is stopped
    kinematic = diagnostics_of(diagnostics, "/uvms/kinematic_cbf")
    before = [s for t, s in kinematic if t < stopped_ns and int(key_values(s)["cycles_in_window"]) > 0]
    assert before and before[0].level == OK, [s.message for s in before]
    # with every QP failed (the fallback damps toward zeta_r, derivation note D17) the state may leave the
    # certified set: the kinematic layer then says so (WARN uncertified: barrier, derivation note D28),
    # never anything else while its inputs flow
    for status in before[1:]:
        values = key_values(status)
        assert status.level == OK or (
            status.level == WARN
            and status.message == "uncertified"
            and values["uncertified_reasons"] == "barrier"
        ), (status.message, values.get("uncertified_reasons"))
    silent = [s for t, s in kinematic if stopped_ns + 1.1e9 < t <= resumed_ns]
    assert silent, "no diagnostics of the kinematic node while the simulator was stopped"
    for status in silent:
        assert status.level == ERROR and status.message == "inputs_stopped", status
        assert key_values(status)["cycles_in_window"] == "0"
    after = [s for t, s in kinematic if t > resumed_ns + 1.1e9 and int(key_values(s)["cycles_in_window"]) > 0]
    assert after and after[0].level == OK, [s.message for s in after]

    # the recorder: nothing from the graph while the simulator is stopped
    recorder = [
        s for t, s in diagnostics_of(diagnostics, "/uvms/recorder") if stopped_ns + 1.1e9 < t <= resumed_ns
    ]
    assert recorder and all(s.level == WARN and s.message == "nothing_received" for s in recorder)

    # the simulator itself: the published tau is the fallback's, no safe command (tau keeps coming)
    simulator = [s for t, s in diagnostics_of(diagnostics, "/uvms/simulator") if t < stopped_ns]
    assert simulator and key_values(simulator[-1])["safe_command_active"] == "false"
