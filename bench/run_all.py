"""`make bench`: model and controller benchmarks in ONE process, one table, bench/results.json.

    tools/with_env python bench/run_all.py        (the Makefile's `bench` target)

    tools/with_env python bench/run_all.py --quick   (the graph benchmark's short runs)

    tools/with_env python bench/run_all.py --quick --graph-only --hogs 1
        (--graph-only: only the graph benchmark and its references, the headless closed loop and the rclpy
        ping-pong; --hogs N: N CPU-bound processes beside them, 0 by default)

Runs bench_model.run(), bench_control.run(), bench_headless.run(), bench_graph.run() (the node graph:
CPU, tau gaps, latency, lockstep real-time factor) and bench_campaign.run() (their docstrings say what
each number measures), prints name / median us / p99 us / notes, and writes bench/results.json with flat
numeric keys (plant_rtf_headless, kinematic_step_us_p99, qp_solve_us_p50, qp_solve_us_p99,
torque_step_us_p99, torque_step_prioritized_us_p99, torque_step_default_us_p99, naive_osqp_ratio,
headless_rtf, headless_rtf_min, headless_rtf_max, graph_cpu_percent_total, graph_tau_max_gap_ms,
e2e_latency_ms_p99, lockstep_rtf,
composed_cpu_percent_total, ...)
plus machine info. Every ratio is computed from numbers of this same run.
The graph's references, measured in the same run under the same load (the --hogs run beside the headless
closed loop, the ping-pong and the graph benchmark, not beside the model, controller and campaign ones):
  graph_cpu_ratio          graph_cpu_s_per_sim_s (the paced graph's processes, CPU s per sim s) /
                           headless_cpu_s_per_sim_s (bench_headless.cpu over the paced run's sim seconds,
                           once before the graph benchmark and once after it: their mean, and
                           headless_cpu_s_per_sim_s_min / _max: the CPU seconds of the same work vary with
                           the machine's load too, 0.13-0.31 per sim s within minutes on a busy 2-core one);
                           composed_cpu_ratio the same for run_graph --composed
  e2e_pingpong_ratio       e2e_latency_ms_p99 / pingpong_ms_p99 (bench_pingpong: plain rclpy, one way);
                           composed_e2e_pingpong_ratio with composed_e2e_latency_ms_p99; target <= 4 (both)
  lockstep_headless_ratio  lockstep_rtf / headless_rtf, target >= 0.25; composed_lockstep_headless_ratio
                           composed_lockstep_rtf / headless_rtf, target >= 0.5
  hogs, graph_only         how the run was made; graph_verdict, composed_verdict (strings) and
                           graph_exit_codes (a dict) from bench_graph
A graph run that fails (non-zero exit, a non-SAFE verdict) is recorded, not fatal: results.json is written
and the exit code is 0 unless the graph benchmark or the ping-pong measured nothing at all (then 1).
Targets (issue): qp_solve_us_p50 < 100, torque_step_us_p99 < 1000, torque_step_default_us_p99 < 1000
(the default controller, issue 22); issue 13: torque_step_us_p99 <= 300,
kinematic_step_us_p99 <= 150.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import datetime
import json
import math
import os
import platform
import signal
import subprocess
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
import bench_pingpong  # noqa: E402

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
        "torque step, default",
        "torque_step_default_us_p50",
        "torque_step_default_us_p99",
        "the default controller (robust rows, certificate); target p99 < 1000",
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
    (
        "torque step default, CPU",
        "torque_step_default_cpu_us_p50",
        "torque_step_default_cpu_us_p99",
        "process CPU time",
    ),
    ("naive OSQP (setup/cycle)", "naive_osqp_us_p50", None, "new OSQP object + setup + solve each cycle"),
]


nan = float("nan")
# A CPU-bound busy loop (tests/test_graph_cpu_hog.py's): it also ends by itself when its parent is gone, so
# not even a run_all killed with SIGKILL leaves one behind
HOG_CODE = (
    "import os\nparent = os.getppid()\nwhile os.getppid() == parent:\n"
    "    for _ in range(100_000):\n        pass\n"
)
# (label, graph ratio, its numerator; composed ratio, its numerator; denominator; target op, graph target,
# composed target): each ratio = numerator / denominator, all from this run
RATIOS = (
    (
        "CPU s per sim s / headless",
        ("graph_cpu_ratio", "graph_cpu_s_per_sim_s"),
        ("composed_cpu_ratio", "composed_cpu_s_per_sim_s"),
        "headless_cpu_s_per_sim_s",
        (None, None, None),
    ),
    (
        "e2e p99 / rclpy ping-pong p99",
        ("e2e_pingpong_ratio", "e2e_latency_ms_p99"),
        ("composed_e2e_pingpong_ratio", "composed_e2e_latency_ms_p99"),
        "pingpong_ms_p99",
        ("<=", 4.0, 4.0),
    ),
    (
        "lockstep RTF / headless RTF",
        ("lockstep_headless_ratio", "lockstep_rtf"),
        ("composed_lockstep_headless_ratio", "composed_lockstep_rtf"),
        "headless_rtf",
        (">=", 0.25, 0.5),
    ),
)


@contextlib.contextmanager
def cpu_hogs(n: int):
    """n CPU-bound processes for the duration of the block, killed at its end (also on an exception,
    Ctrl-C or SIGTERM)."""
    procs = []
    old = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # SIGTERM: unwind through finally
    try:
        for _ in range(n):
            procs.append(subprocess.Popen([sys.executable, "-c", HOG_CODE]))
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()
        signal.signal(signal.SIGTERM, old)


def ratio(a, b) -> float:
    """a / b, nan when either is missing (None / nan) or b is 0."""
    if a is None or b is None or not b or math.isnan(a) or math.isnan(b):
        return nan
    return float(a) / float(b)


def met(value, op, target) -> float:
    """1.0 / 0.0: value op target; nan when value is."""
    if op is None or math.isnan(value):
        return nan
    return float(value <= target if op == "<=" else value >= target)


def met_text(flag) -> str:
    return "n/a" if math.isnan(flag) else ("MET" if flag else "NOT MET")


def pingpong_or_nothing() -> dict:
    """bench_pingpong.run(), or {} with the reason printed (the graph's numbers are still worth writing)."""
    try:
        return bench_pingpong.run(verbose=False)
    except Exception as exc:  # noqa: BLE001
        print(f"[run_all] ping-pong not measured: {exc}", file=sys.stderr)
        return {}


def bracket(before, after) -> dict:
    """Two bench_headless.cpu() results as one: the mean CPU s per sim s, its min and max."""
    v = (before["headless_cpu_s_per_sim_s"], after["headless_cpu_s_per_sim_s"])
    sim_s = before["headless_cpu_sim_s"]
    return dict(
        headless_cpu_s_per_sim_s=sum(v) / 2,
        headless_cpu_s_per_sim_s_min=min(v),
        headless_cpu_s_per_sim_s_max=max(v),
        headless_cpu_sim_s=sim_s,
    )


def graph_ratios(res) -> None:
    """The ratios of RATIOS into res, with their *_target_met flags (1 / 0, nan when not measured)."""
    for _, (gkey, gnum), (ckey, cnum), den, (op, gt, ct) in RATIOS:
        for key, num, target in ((gkey, gnum, gt), (ckey, cnum, ct)):
            res[key] = ratio(res.get(num), res.get(den))
            if op is not None:
                res[key + "_target_met"] = met(res[key], op, target)


def print_graph_ratios(res, strings) -> None:
    """The ratios, graph and composed side by side; the numbers they are made of; the verdicts."""
    v = collections.defaultdict(lambda: nan, res)  # nan: not measured
    print(f"{'ratio, this run, hogs ' + format(res['hogs'], 'g'):32s} {'graph':>8s} {'composed':>9s}  target")
    for label, (gkey, _), (ckey, _), _, (op, gt, ct) in RATIOS:
        target = "-"
        if op is not None:
            gmet, cmet = met_text(v[gkey + "_target_met"]), met_text(v[ckey + "_target_met"])
            target = f"{op} {gt:g} {gmet} / {op} {ct:g} {cmet}"
        print(f"{label:32s} {v[gkey]:8.2f} {v[ckey]:9.2f}  {target}  ({gkey}, {ckey})")
    print(
        f"  of: CPU s per sim s graph {v['graph_cpu_s_per_sim_s']:.3f}, composed "
        f"{v['composed_cpu_s_per_sim_s']:.3f}, headless {v['headless_cpu_s_per_sim_s']:.3f} (before / "
        f"after the graph {v['headless_cpu_s_per_sim_s_min']:.3f}-{v['headless_cpu_s_per_sim_s_max']:.3f}); "
        f"e2e p99 "
        f"{v['e2e_latency_ms_p99']:.2f} / {v['composed_e2e_latency_ms_p99']:.2f} ms, ping-pong one way "
        f"p50 {v['pingpong_ms_p50']:.3f} p99 {v['pingpong_ms_p99']:.3f} ms (forward alone p99 "
        f"{v['pingpong_forward_ms_p99']:.3f}); RTF lockstep {v['lockstep_rtf']:.2f} / "
        f"{v['composed_lockstep_rtf']:.2f}, headless {v['headless_rtf']:.2f}"
    )
    for run, key in (("paced", "graph"), ("composed", "composed")):
        print(
            f"verdict {run}: {strings[key + '_verdict']} (bounds kept {v[key + '_bounds_kept']:g}, delayed "
            f"cycles {v[key + '_delayed_cycles']:g}, late unflagged {v[key + '_late_unflagged']:g}, "
            f"actuation delay p99 {v[key + '_actuation_delay_ms_p99']:.2f} ms; certified "
            f"{100.0 * v[key + '_certified_fraction']:.1f} % of the cycles, {v[key + '_margin_s']:.1f} sim s "
            "uncertified for margin)"
        )
    failed = {k: c for k, c in strings["graph_exit_codes"].items() if c.get("run_graph") != 0}
    print(f"graph runs with a non-zero exit: {failed or 'none'}")


def main(out_path=os.path.join(HERE, "results.json"), graph_quick=False, graph_only=False, hogs=0) -> int:
    parts = []
    if not graph_only:
        parts += [bench_model.run(verbose=False), bench_control.run()]
    with cpu_hogs(hogs):  # the graph and its references, under the same load
        closed_loop = bench_headless.run(verbose=False)
        pingpong = pingpong_or_nothing()
        paced_s = bench_graph.QUICK_PACED_S if graph_quick else bench_graph.PACED_S
        cpu_before = bench_headless.cpu(paced_s)
        graph = bench_graph.run(quick=graph_quick, verbose=False)
        headless_cpu = bracket(cpu_before, bench_headless.cpu(paced_s))
    parts += [closed_loop, pingpong, graph, headless_cpu]
    if not graph_only:
        parts.append(bench_campaign.run(verbose=False))  # last: it uses every core
    res = {}
    for d in parts:
        for k, v in d.items():
            if isinstance(v, bool):
                continue
            if isinstance(v, (int, float)):
                res[k] = float(v)
    strings = {k: graph.get(k) for k in ("graph_verdict", "composed_verdict", "graph_exit_codes")}
    res.update(hogs=float(hogs), graph_only=float(graph_only), graph_quick=float(graph_quick))
    graph_ratios(res)
    if not graph_only:
        res["qp_target_met"] = float(res["qp_solve_us_p50"] < 100.0)
        res["torque_step_target_met"] = float(res["torque_step_us_p99"] < 1000.0)
        res["torque_step_default_target_met"] = float(res["torque_step_default_us_p99"] < 1000.0)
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
        plant_method=str(parts[0].get("plant_method", "")) if not graph_only else "",
    )
    out = dict(res, **strings, **info)
    print(f"{'name':26s} {'median us':>10s} {'p99 us':>10s}  notes")
    if not graph_only:
        print_model_rows(res)
    print_graph_rows(res)
    print_graph_ratios(res, strings)
    if not graph_only:
        print(
            f"targets: qp_solve_us_p50 < 100 {'MET' if res['qp_target_met'] else 'NOT MET'}; "
            f"torque_step_us_p99 < 1000 {'MET' if res['torque_step_target_met'] else 'NOT MET'}; "
            f"torque_step_default_us_p99 < 1000 "
            f"{'MET' if res['torque_step_default_target_met'] else 'NOT MET'}"
        )
    print(f"(cpu_count {os.cpu_count()}, load {load1:.2f}, python {info['python_version']}, hogs {hogs})")
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=2, sort_keys=True)
    print(f"wrote {out_path}")
    unmeasured = [
        name
        for name, keys in (
            (
                "graph",
                (
                    "graph_cpu_percent_total",
                    "lockstep_rtf",
                    "composed_cpu_percent_total",
                    "composed_lockstep_rtf",
                ),
            ),
            ("ping-pong", ("pingpong_ms_p99",)),
        )
        if all(k not in res for k in keys)
    ]
    if unmeasured:
        print(f"[run_all] measured nothing: {', '.join(unmeasured)}", file=sys.stderr)
        return 1
    return 0


def print_model_rows(res) -> None:
    for label, km, kp, note in ROWS:
        med = res.get(km, float("nan"))
        p99 = res.get(kp, float("nan")) if kp else float("nan")
        print(f"{label:26s} {med:10.1f} {p99:10.1f}  {note}")
    print(
        f"{'step p99 range':26s} {'':>10s} {'':>10s}  kinematic {res['kinematic_step_us_p99_min']:.0f}-"
        f"{res['kinematic_step_us_p99_max']:.0f} us, torque {res['torque_step_us_p99_min']:.0f}-"
        f"{res['torque_step_us_p99_max']:.0f} us over {res['step_timing_repeats']:g} timings of the paper "
        f"loop in this run, the default's {res['torque_step_default_us_p99_min']:.0f}-"
        f"{res['torque_step_default_us_p99_max']:.0f} us over as many (the steps above: their median)"
    )
    print(f"{'plant_rtf_headless':26s} {res['plant_rtf_headless']:10.1f} {'':>10s}  x real time, plant alone")
    print(f"{'naive_osqp_ratio':26s} {res['naive_osqp_ratio']:10.1f} {'':>10s}  naive / persistent, same run")
    print(
        f"{'campaign_runs_per_hour':26s} {res['campaign_runs_per_hour']:10.0f} {'':>10s}  60 s envelope runs "
        f"on "
        f"{res['campaign_workers']:g} worker(s) (one run {res['campaign_run_wall_s_median']:.1f} s)"
    )


def print_graph_rows(res) -> None:
    print(
        f"{'headless_rtf':26s} {res['headless_rtf']:10.1f} {'':>10s}  x real time, closed loop (paper, "
        f"{res['headless_sim_seconds']:g} s, median of {res['headless_repeats']:g}; min "
        f"{res['headless_rtf_min']:.1f}, max {res['headless_rtf_max']:.1f})"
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
    g = {k: res.get(k, nan) for k in graph_keys}  # nan: a number analyze or a failed run could not give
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
        f"{'rclpy ping-pong':26s} {res.get('pingpong_ms_p50', nan) * 1e3:10.1f} "
        f"{res.get('pingpong_ms_p99', nan) * 1e3:10.1f}  one way (round trip / 2), WrenchStamped at 100 Hz, "
        f"{res.get('pingpong_count', nan):g} messages, {res.get('pingpong_lost', nan):g} lost"
    )


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="the graph benchmark's short runs")
    p.add_argument(
        "--graph-only",
        action="store_true",
        help="only the graph benchmark and its references (headless closed loop, rclpy ping-pong)",
    )
    p.add_argument(
        "--hogs", type=int, default=0, help="CPU-bound processes beside the graph and its references (0)"
    )
    args = p.parse_args(argv)
    if args.hogs < 0:
        p.error("--hogs must be >= 0")
    return main(graph_quick=args.quick, graph_only=args.graph_only, hogs=args.hogs)


if __name__ == "__main__":
    sys.exit(cli())
