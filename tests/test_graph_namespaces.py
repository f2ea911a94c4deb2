"""Two graphs in ONE ROS domain at the same time, under two namespaces (/a and /b, each with its private
clock, as run_graph --namespace NS --private-clock), without cross-talk.

The check that would fail on cross-talk: both graphs run in lockstep, where a graph's recorded tau equals
the headless run of its scenario and seed exactly; graph B runs another noise seed, so its data differ
from graph A's. If a controller of one graph had computed from the other graph's plant, or a simulator
had applied the other graph's tau, the recorded tau would no longer equal its own headless run, and a
bag holding the other graph's messages would have two tau per period. The test also shows that the
check can fail: it rejects each graph's tau against the other graph's headless run, and the merged tau
streams of both graphs (what one topic would carry had both graphs run in the same namespace)."""

import numpy as np
from graph_harness import diagnostics_of, read_bag, stamp, start_graph, wait_for_exit

from uvms_bringup.domain import exclusive_domain, isolated_env
from uvms_bringup.run_graph import write_scenario
from uvms_headless.loop import run_headless
from uvms_ros_common.topics import PROJECT_TOPICS, absolute
from uvms_scenario.scenario import load_scenario

DURATION_S = 3.0
NAMES = ("recorder", "kinematic_cbf", "dynamic_cbf", "simulator")


def own_data_only(tau_messages, headless):
    """The cross-talk check: True when a graph's recorded tau messages are exactly one per period and
    equal, period by period, to the headless run of the graph's own scenario and seed."""
    recorded = {int(round(stamp(m.header.stamp) * 100)): np.array(m.tau) for _, m in tau_messages}
    ticks = [int(round(t * 100)) for t in headless.t]
    if len(recorded) != len(tau_messages) or not set(ticks) <= set(recorded):
        return False
    return max(float(np.max(np.abs(recorded[k] - headless.tau[i]))) for i, k in enumerate(ticks)) <= 1e-9


def test_two_graphs_in_one_domain_under_two_namespaces_do_not_cross_talk(tmp_path):
    # graph B: another noise seed (paper.yaml has seed 7)
    scenarios = {"/a": load_scenario("paper"), "/b": load_scenario("paper").with_overrides({"seed": 8})}
    graphs = {}
    with exclusive_domain() as domain:
        env = isolated_env(domain)
        try:
            for ns, scenario in scenarios.items():
                workdir = tmp_path / ns.strip("/")
                workdir.mkdir()
                scenario_file = write_scenario(scenario, workdir, f"(namespace {ns})")
                graphs[ns] = start_graph(
                    env,
                    workdir,
                    duration=DURATION_S,
                    namespace=ns,
                    private_clock=True,
                    scenario_file=scenario_file,
                )
            sim_codes = {ns: wait_for_exit(graph, "simulator", 120.0) for ns, (graph, _) in graphs.items()}
        finally:
            codes = {ns: graph.stop_all() for ns, (graph, _) in graphs.items()}
    assert sim_codes == {"/a": 0, "/b": 0} and all(set(c.values()) == {0} for c in codes.values()), codes

    bags = {ns: read_bag(bag) for ns, (_, bag) in graphs.items()}
    for ns, other in (("/a", "/b"), ("/b", "/a")):
        # each bag: the graph's own topics under its namespace (its clock too), and the global /diagnostics
        own = {absolute(t, ns) for t in PROJECT_TOPICS if t != "/clock"} | {f"{ns}/clock"}
        assert set(bags[ns]) == own, set(bags[ns]) ^ own
        # /diagnostics is global: it holds both graphs' nodes, each named in its namespace
        names = {s.name for _, m in bags[ns]["/diagnostics"] for s in m.status}
        assert {f"{ns}/{n}" for n in NAMES} <= names <= {f"{g}/{n}" for g in ("/a", "/b") for n in NAMES}
        assert diagnostics_of(bags[ns]["/diagnostics"], f"{ns}/dynamic_cbf")

    headless = {ns: run_headless(scenario, duration=DURATION_S) for ns, scenario in scenarios.items()}
    tau = {ns: bags[ns][absolute("tau", ns)] for ns in scenarios}
    assert own_data_only(tau["/a"], headless["/a"]) and own_data_only(tau["/b"], headless["/b"])
    # the check can fail: it tells the graphs apart, and the tau a recorder would have seen had both graphs
    # run in ONE namespace (both graphs' messages on one topic) fails it
    assert not own_data_only(tau["/a"], headless["/b"]) and not own_data_only(tau["/b"], headless["/a"])
    both = sorted(tau["/a"] + tau["/b"], key=lambda item: item[0])
    assert not own_data_only(both, headless["/a"]) and not own_data_only(both, headless["/b"])
