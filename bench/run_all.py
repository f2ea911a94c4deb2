"""`make bench`: model and controller benchmarks in ONE process, one table, bench/results.json.

    tools/with_env python bench/run_all.py        (the Makefile's `bench` target)

    tools/with_env python bench/run_all.py --quick   (the graph benchmark's short runs)

Runs bench_model.run(), bench_control.run(), bench_headless.run(), bench_graph.run() (the node graph:
CPU, tau gaps, latency, lockstep real-time factor) and bench_campaign.run() (their docstrings say what
each number measures), prints name / median us / p99 us / notes, and writes bench/results.json with flat
numeric keys (plant_rtf_headless, kinematic_step_us_p99, qp_solve_us_p50, qp_solve_us_p99,
torque_step_us_p99, torque_step_prioritized_us_p99, naive_osqp_ratio, headless_rtf, headless_rtf_min,
headless_rtf_max, graph_cpu_percent_total, graph_tau_max_gap_ms, e2e_latency_ms_p99, lockstep_rtf,
composed_cpu_percent_total, ...)
plus machine info. Every ratio is computed from numbers of this same run.
Targets (issue): qp_solve_us_p50 < 100, torque_step_us_p99 < 1000; issue 13: torque_step_us_p99 <= 300,
kinematic_step_us_p99 <= 150.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "ros2_ws", "src")
for p in (HERE, os.path.join(SRC, "uvms_cbf_control"), os.path.join(SRC, "uvms_model")):
    p = os.path.abspath(p)
    if p not in sys.path:
        sys.path.insert(0, p)

import bench_campaign  # noqa: E402
import bench_control  # noqa: E402
import bench_graph  # noqa: E402
import bench_headless  # noqa: E402
import bench_model  # noqa: E402

ROWS = [  # (label, median key, p99 key, notes)
    ("plant step (model)", "plant_step_us_median", "plant_step_us_p99", "1 kHz plant integration step"),
    ("model.terms", "terms_us_median", "terms_us_p99", "M, c, d, g, J at one state"),
    ("kinematic step", "kinematic_step_us_p50", "kinematic_step_us_p99", "KinematicCBF.step, 100 Hz"),
    (
        "QP update+solve",
        "qp_solve_us_p50",
        "qp_solve_us_p99",
        "OSQP update + solve (TorqueQP.solve); target p50 < 100",
    ),
    (
        "QP checked (solve_time_s)",
        "qp_checked_us_p50",
        "qp_checked_us_p99",
        "update+solve, tight re-solve if needed, row checks",
    ),
    (
        "torque step",
        "torque_step_us_p50",
        "torque_step_us_p99",
        "whole ControllerCore.torque_step; target p99 < 1000 (issue 13: 300)",
    ),
    (
        "torque step, prioritized",
        "torque_step_prioritized_us_p50",
        "torque_step_prioritized_us_p99",
        "the same, dynamic.row_set: prioritized (23 rows)",
    ),
    (
        "kinematic step after idle",
        "kinematic_step_after_idle_us_p50",
        "kinematic_step_after_idle_us_p99",
        "after an 8 ms sleep each, as a graph node",
    ),
    (
        "torque step after idle",
        "torque_step_after_idle_us_p50",
        "torque_step_after_idle_us_p99",
        "after an 8 ms sleep each, as a graph node",
    ),
    ("kinematic step, CPU", "kinematic_step_cpu_us_p50", "kinematic_step_cpu_us_p99", "process CPU time"),
    ("torque step, CPU", "torque_step_cpu_us_p50", "torque_step_cpu_us_p99", "process CPU time"),
    (
        "torque step prio., CPU",
        "torque_step_prioritized_cpu_us_p50",
        "torque_step_prioritized_cpu_us_p99",
        "process CPU time",
    ),
    ("naive OSQP (setup/cycle)", "naive_osqp_us_p50", None, "new OSQP object + setup + solve each cycle"),
]


nan = float("nan")


def main(out_path=os.path.join(HERE, "results.json"), graph_quick: bool = False) -> dict:
    model = bench_model.run(verbose=False)
    ctrl = bench_control.run()
    closed_loop = bench_headless.run(verbose=False)
    graph = bench_graph.run(quick=graph_quick, verbose=False)
    campaign = bench_campaign.run(verbose=False)  # last: it uses every core
    res = {}
    for d in (model, ctrl, closed_loop, graph, campaign):
        for k, v in d.items():
            if isinstance(v, bool):
                continue
            if isinstance(v, (int, float)):
                res[k] = float(v)
    res["qp_target_met"] = float(res["qp_solve_us_p50"] < 100.0)
    res["torque_step_target_met"] = float(res["torque_step_us_p99"] < 1000.0)
    try:
        load1 = os.getloadavg()[0]
    except OSError:
        load1 = float("nan")
    res.update(cpu_count=float(os.cpu_count() or 0), load_avg_1min=load1)
    info = dict(
        python_version=platform.python_version(),
        platform=platform.platform(),
        machine=platform.machine(),
        processor=platform.processor(),
        timestamp=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        plant_method=str(model.get("plant_method", "")),
    )
    out = dict(res, **info)
    print(f"{'name':26s} {'median us':>10s} {'p99 us':>10s}  notes")
    for label, km, kp, note in ROWS:
        med = res.get(km, float("nan"))
        p99 = res.get(kp, float("nan")) if kp else float("nan")
        print(f"{label:26s} {med:10.1f} {p99:10.1f}  {note}")
    print(
        f"{'step p99 range':26s} {'':>10s} {'':>10s}  kinematic {res['kinematic_step_us_p99_min']:.0f}-"
        f"{res['kinematic_step_us_p99_max']:.0f} us, torque {res['torque_step_us_p99_min']:.0f}-"
        f"{res['torque_step_us_p99_max']:.0f} us over {res['step_timing_repeats']:g} timings of the paper "
        "loop in this run (the steps above: their median)"
    )
    print(f"{'plant_rtf_headless':26s} {res['plant_rtf_headless']:10.1f} {'':>10s}  x real time, plant alone")
    print(f"{'naive_osqp_ratio':26s} {res['naive_osqp_ratio']:10.1f} {'':>10s}  naive / persistent, same run")
    print(
        f"{'headless_rtf':26s} {res['headless_rtf']:10.1f} {'':>10s}  x real time, closed loop (paper, "
        f"{res['headless_sim_seconds']:g} s, median of {res['headless_repeats']:g}; min "
        f"{res['headless_rtf_min']:.1f}, max {res['headless_rtf_max']:.1f})"
    )
    print(
        f"{'campaign_runs_per_hour':26s} {res['campaign_runs_per_hour']:10.0f} {'':>10s}  60 s envelope runs "
        f"on "
        f"{res['campaign_workers']:g} worker(s) (one run {res['campaign_run_wall_s_median']:.1f} s)"
    )
    graph_keys = (
        "graph_cpu_percent_total",
        "graph_tau_max_gap_ms",
        "e2e_latency_ms_p99",
        "graph_paced_sim_s",
        "graph_cpu_steal_percent",
        "graph_ticks_missed",
        "composed_ticks_missed",
        "composed_e2e_latency_ms_p99",
        "composed_lockstep_rtf",
        "torque_compute_ms_p50",
        "torque_compute_ms_p99",
    )
    graph_keys += ("lockstep_rtf", "lockstep_sim_s", "composed_cpu_percent_total", "composed_tau_max_gap_ms")
    g = {k: res.get(k, nan) for k in graph_keys}  # nan: a number analyze could not give (no latency match)
    print(
        f"{'graph (paced, real time)':26s} {g['graph_cpu_percent_total']:10.1f} {'':>10s}  % of one "
        f"core, sum of the graph's processes; tau max gap {g['graph_tau_max_gap_ms']:.1f} ms wall, "
        f"{g['graph_ticks_missed']:g} tick(s) missed, "
        f"e2e latency p99 {g['e2e_latency_ms_p99']:.2f} ms (torque cycle compute p50 "
        f"{g['torque_compute_ms_p50']:.2f}, p99 {g['torque_compute_ms_p99']:.2f} ms; "
        f"{g['graph_paced_sim_s']:g} s run; CPU steal "
        f"{g['graph_cpu_steal_percent']:.1f} %)"
    )
    print(
        f"{'lockstep_rtf':26s} {g['lockstep_rtf']:10.2f} {'':>10s}  x real time, lockstep graph "
        f"({g['lockstep_sim_s']:g} s run)"
    )
    print(
        f"{'composed (one process)':26s} {g['composed_cpu_percent_total']:10.1f} {'':>10s}  % of one "
        f"core, run_graph --composed, same paced run; tau max gap {g['composed_tau_max_gap_ms']:.1f} ms, "
        f"{g['composed_ticks_missed']:g} tick(s) missed, e2e latency p99 "
        f"{g['composed_e2e_latency_ms_p99']:.2f} ms, "
        f"lockstep {g['composed_lockstep_rtf']:.2f} x real time"
    )
    print(
        f"targets: qp_solve_us_p50 < 100 {'MET' if res['qp_target_met'] else 'NOT MET'}; "
        f"torque_step_us_p99 < 1000 {'MET' if res['torque_step_target_met'] else 'NOT MET'} "
        f"(cpu_count {os.cpu_count()}, load {load1:.2f}, python {info['python_version']})"
    )
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=2, sort_keys=True)
    print(f"wrote {out_path}")
    return out


if __name__ == "__main__":
    main(graph_quick="--quick" in sys.argv[1:])
