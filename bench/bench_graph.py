"""Benchmark of the node graph (a script, not a test).

    tools/with_env python bench/bench_graph.py [--quick]

Runs the paper scenario through `run_graph` three times, in a temporary directory:

  paced run  (`run_graph --scenario paper --duration D`, real time, D = 60 s, --quick 10 s): every
             graph process (recorder, scene_publisher, kinematic_cbf, dynamic_cbf, simulator; not
             run_graph's own progress node) is sampled with psutil; CPU% = CPU seconds / wall seconds x 100
             over the steady part of the run, from run_graph's first progress line with sim time > 0 to
             its last one (start-up imports and the end excluded). Then `analyze`'s report of its bag.
  lockstep   (`run_graph --scenario paper --lockstep --duration L`, L = 20 s, --quick 5 s, unpaced): sim
             seconds per wall second, from the recorded /uvms/tau (header stamps = sim time, bag log
             times = wall time; start-up excluded).

Keys (flat, into bench/results.json through run_all.py):
  graph_cpu_percent_total      sum of the graph processes' CPU% (100 = one core) in the paced run
  graph_cpu_percent_<node>     each process's share
  graph_tau_max_gap_ms         largest wall-clock gap between consecutive /uvms/tau in the paced bag
                               (analyze: tau_max_gap_ms_wall; the sim-stamp gap is graph_tau_max_gap_ms_sim)
  graph_ticks_missed           control ticks with no tau in the paced bag: over the tau header stamps (sim
                               time), each gap of more than 1.5 periods counts round(gap / period) - 1
  e2e_latency_ms_p50 / _p99    analyze's wrench -> tau latency of the paced run: ControllerStatus.e2e_latency,
                               wrench publication (DDS source timestamp) -> tau publication, never negative;
                               e2e_latency_log_ms_p99 the recorder's view (bag log times) beside it
  torque_compute_ms_p50 / _p99 analyze's torque_compute_ms_*: the torque cycle's own wall time in the paced
                               run (ControllerStatus.compute_time: input snapshot and core step), the part
                               of e2e_latency spent in the cycle; compare bench_control's
                               torque_step_after_idle_us_*
  lockstep_rtf                 sim s per wall s of the lockstep run
  composed_cpu_percent_total   the paced run again with `run_graph --composed` (every node in one process,
                               one executor): that process's CPU%; composed_tau_max_gap_ms,
                               composed_ticks_missed, composed_e2e_latency_ms_p99 as above for that
                               run; composed_lockstep_rtf the lockstep run with --composed
  graph_paced_sim_s, lockstep_sim_s, graph_cpu_window_s: what was measured
Before/after: run this script in an older checkout's environment (`cd OLD && tools/with_env python
/path/to/this/bench/bench_graph.py`): it measures that checkout's graph the same way; a key its analyze
does not report is null (n/a).
Absolute numbers depend on the machine's load (a 2-core machine running other work depresses every one
of them); load_avg_1min is recorded beside them, and graph_cpu_steal_percent: the share of the machine's CPU
time the hypervisor gave to other guests during the graph runs (/proc/stat steal; seen 1-10 % here, and the
latency percentiles and missed ticks follow it).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

PACED_S, LOCKSTEP_S = 60.0, 20.0  # the paper scenario's whole 60 s paced (issue 13: no missed tick over 60 s)
QUICK_PACED_S, QUICK_LOCKSTEP_S = 10.0, 5.0
CONTROL_PERIOD_S = 0.01  # the paper scenario's control period (100 Hz)
GRAPH_NODES = ("recorder", "scene_publisher", "kinematic_cbf", "dynamic_cbf", "simulator", "composed")
PROGRESS = re.compile(r"\[run_graph\] t =\s*([0-9.]+)")


def run_graph_cmd(out_dir, bag_name, duration, *extra):
    """The run_graph command line (this Python, so it runs in the caller's environment)."""
    return [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "paper",
        "--duration",
        str(duration),
        "--output-dir",
        str(out_dir),
        "--bag-name",
        bag_name,
        *extra,
    ]


def node_of(proc) -> str | None:
    """The graph node a psutil process runs (its executable's name on the command line), or None."""
    try:
        cmd = proc.cmdline()
    except Exception:  # noqa: BLE001 - a process that just left
        return None
    for arg in cmd[:3]:
        base = os.path.basename(arg)
        if base in GRAPH_NODES:
            return base
    return None


def cpu_snapshot(root) -> dict:
    """{node: user + system CPU seconds} of the graph processes below psutil process root."""
    out = {}
    for child in root.children(recursive=True):
        name = node_of(child)
        if name is None:
            continue
        try:
            t = child.cpu_times()
        except Exception:  # noqa: BLE001
            continue
        out[name] = out.get(name, 0.0) + t.user + t.system
    return out


def paced_run(tmp, duration, bag="paced", *extra) -> dict:
    """CPU% per graph process over the steady part of a real-time run, and analyze's report of its bag."""
    import psutil

    proc = subprocess.Popen(
        run_graph_cmd(tmp, bag, duration, *extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    root = psutil.Process(proc.pid)
    first = last = None  # (wall, cpu snapshot) at the first / latest progress line with sim time > 0
    lines = []
    for line in proc.stdout:
        lines.append(line)
        m = PROGRESS.search(line)
        if m and float(m.group(1)) > 0.0:
            snap = (time.monotonic(), cpu_snapshot(root))
            if first is None:
                first = snap
            else:
                last = snap
    code = proc.wait()
    if code != 0 or first is None or last is None:
        raise RuntimeError(f"paced run_graph failed (exit {code}):\n{''.join(lines[-30:])}")
    window = last[0] - first[0]
    res = {"graph_cpu_window_s": window, "graph_paced_sim_s": float(duration)}
    total = 0.0
    for name in GRAPH_NODES:
        if name in last[1] and name in first[1]:
            pct = 100.0 * (last[1][name] - first[1][name]) / window
            res[f"graph_cpu_percent_{name}"] = pct
            total += pct
    res["graph_cpu_percent_total"] = total
    from uvms_analysis.bag_run import load_run

    arrays, _, rep = load_run(os.path.join(tmp, bag))
    res["graph_ticks_missed"] = ticks_missed(arrays.tau.stamp_ns)
    # rep.get: an older checkout's analyze (module docstring, before/after) lacks the newer keys
    for key, rep_key in (
        ("graph_tau_max_gap_ms", "tau_max_gap_ms_wall"),
        ("graph_tau_max_gap_ms_sim", "tau_max_gap_ms"),
        ("e2e_latency_ms_p50", "e2e_latency_ms_p50"),
        ("e2e_latency_ms_p99", "e2e_latency_ms_p99"),
        ("e2e_latency_ms_max", "e2e_latency_ms_max"),
        ("e2e_latency_ms_min", "e2e_latency_ms_min"),
        ("e2e_latency_log_ms_p99", "e2e_latency_log_ms_p99"),
        ("torque_compute_ms_p50", "torque_compute_ms_p50"),
        ("torque_compute_ms_p99", "torque_compute_ms_p99"),
    ):
        res[key] = rep.get(rep_key)
    return res


def ticks_missed(stamp_ns, period_s=CONTROL_PERIOD_S) -> int:
    """Control ticks with no message in a series of header stamps (ns): each gap of more than 1.5 periods
    counts round(gap / period) - 1 (the controllers' own count, ControllerStatus.message)."""
    import numpy as np

    gaps = np.diff(np.asarray(stamp_ns, dtype=np.int64)) * 1e-9 / period_s
    return int(np.sum(np.where(gaps > 1.5, np.round(gaps) - 1.0, 0.0)))


def tau_rtf(bag_dir) -> float:
    """Sim seconds per wall second over the recorded /uvms/tau (header stamps / bag log times)."""
    from uvms_analysis.bag_run import load_run

    arrays, _, _ = load_run(bag_dir)
    s, w = arrays.tau.stamp_ns, arrays.tau.log_ns
    return float((s[-1] - s[0]) / (w[-1] - w[0]))


def lockstep_run(tmp, duration, bag="lockstep", *extra) -> dict:
    run = subprocess.run(
        run_graph_cmd(tmp, bag, duration, "--lockstep", "--quiet", *extra),
        capture_output=True,
        text=True,
        timeout=600,
    )
    if run.returncode != 0:
        raise RuntimeError(f"lockstep run_graph failed (exit {run.returncode}):\n{run.stdout}{run.stderr}")
    return {"lockstep_rtf": tau_rtf(os.path.join(tmp, bag)), "lockstep_sim_s": float(duration)}


def cpu_times_total() -> list:
    """The machine's CPU time counters (/proc/stat: user nice system idle iowait irq softirq steal)."""
    with open("/proc/stat") as f:
        return [int(v) for v in f.readline().split()[1:9]]


def steal_percent(before, after) -> float:
    """Steal time (the hypervisor running other guests) in % of all CPU time between two cpu_times_total()."""
    d = [b - a for a, b in zip(before, after)]
    return 100.0 * d[7] / max(sum(d), 1)


def run(quick: bool = False, verbose: bool = True) -> dict:
    paced_s, lock_s = (QUICK_PACED_S, QUICK_LOCKSTEP_S) if quick else (PACED_S, LOCKSTEP_S)
    t0 = time.monotonic()
    stat0 = cpu_times_total()
    with tempfile.TemporaryDirectory(prefix="uvms_bench_graph_") as tmp:
        res = paced_run(tmp, paced_s)
        res.update(lockstep_run(tmp, lock_s))
        # the same paced run with every node in one process (run_graph --composed)
        comp = paced_run(tmp, paced_s, "composed", "--composed")
        res["composed_cpu_percent_total"] = comp["graph_cpu_percent_total"]
        res["composed_tau_max_gap_ms"] = comp["graph_tau_max_gap_ms"]
        res["composed_ticks_missed"] = comp["graph_ticks_missed"]
        res["composed_e2e_latency_ms_p99"] = comp["e2e_latency_ms_p99"]
        res["composed_lockstep_rtf"] = lockstep_run(tmp, lock_s, "composed_lockstep", "--composed")[
            "lockstep_rtf"
        ]
    res["graph_bench_wall_s"] = time.monotonic() - t0
    res["graph_load_avg_1min"] = os.getloadavg()[0]
    res["graph_cpu_steal_percent"] = steal_percent(stat0, cpu_times_total())
    if verbose:
        print(summary(res, paced_s, lock_s))
    return res


def fmt(value, spec=".2f") -> str:
    """A number as spec, or n/a for a key the measured checkout does not report (None)."""
    return "n/a" if value is None else format(value, spec)


def summary(r, paced_s, lock_s) -> str:
    """The printed summary of run()'s result r."""
    nodes = ", ".join(
        f"{n} {r[f'graph_cpu_percent_{n}']:.1f}" for n in GRAPH_NODES if f"graph_cpu_percent_{n}" in r
    )
    return (
        f"paced paper run {paced_s:g} s: graph CPU {r['graph_cpu_percent_total']:.1f} % of one core "
        f"over {r['graph_cpu_window_s']:.1f} s ({nodes}); tau max gap "
        f"{fmt(r['graph_tau_max_gap_ms'], '.1f')} ms wall, {r['graph_ticks_missed']} tick(s) missed; "
        f"e2e latency p50 {fmt(r['e2e_latency_ms_p50'])} ms, "
        f"p99 {fmt(r['e2e_latency_ms_p99'])} ms (of which the torque cycle's compute p50 "
        f"{fmt(r['torque_compute_ms_p50'])}, p99 {fmt(r['torque_compute_ms_p99'])} ms)\n"
        f"lockstep paper run {lock_s:g} s: {r['lockstep_rtf']:.2f} x real time\n"
        f"composed (one process) paced run {paced_s:g} s: CPU {r['composed_cpu_percent_total']:.1f} % of "
        f"one core; tau max gap {fmt(r['composed_tau_max_gap_ms'], '.1f')} ms wall, "
        f"{r['composed_ticks_missed']} tick(s) missed; e2e latency p99 "
        f"{fmt(r['composed_e2e_latency_ms_p99'])} ms; lockstep {r['composed_lockstep_rtf']:.2f} x "
        "real time\n"
        f"({r['graph_bench_wall_s']:.0f} s wall, load average {r['graph_load_avg_1min']:.2f}, "
        f"CPU steal {r['graph_cpu_steal_percent']:.1f} %)"
    )


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--quick", action="store_true", help=f"{QUICK_PACED_S:g} s paced, {QUICK_LOCKSTEP_S:g} s lockstep"
    )
    args = p.parse_args(argv)
    run(quick=args.quick)


if __name__ == "__main__":
    main()
