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
  graph_cpu_s_per_sim_s        the graph processes' CPU seconds per sim second over the same window (sim
                               time from the progress lines): run_all's graph_cpu_ratio
  graph_verdict                analyze's verdict label of the paced bag ("SAFE", "TIMING FAILURE",
                               "UNSAFE, TIMING FAILURE", ...; a string), beside it graph_bounds_kept (0/1),
                               graph_delayed_cycles, graph_late_unflagged, graph_actuation_delay_ms_p99,
                               graph_certified_fraction (the share of torque cycles the controller
                               certified, derivation note D28) and graph_margin_s (sim s uncertified with
                               reason margin: the delay-compensated velocity margins that do not fit)
  lockstep_rtf                 sim s per wall s of the lockstep run
  composed_cpu_percent_total   the paced run again with `run_graph --composed` (every node in one process,
                               one executor): that process's CPU%; composed_cpu_s_per_sim_s,
                               composed_tau_max_gap_ms, composed_ticks_missed, composed_e2e_latency_ms_p99,
                               composed_verdict, composed_bounds_kept, ... as above for that run;
                               composed_lockstep_rtf the lockstep run with --composed
  graph_exit_codes             {paced | lockstep | composed | composed_lockstep: {"run_graph": its exit code,
                               node: exit code}} (a dict); graph_runs_failed the runs that exited non-zero
  graph_paced_sim_s, lockstep_sim_s, graph_cpu_window_s (wall), graph_cpu_sim_window_s: what was measured
A run that fails (a node exits non-zero, e.g. the simulator stopping a diverging plant: stop_reason
DIVERGING, exit 1) does not stop the benchmark: it is measured as far as it got (its bag, if written, is
analysed), the keys it could not give are absent or None, and its exit codes are recorded.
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
import ast
import contextlib
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

PACED_S, LOCKSTEP_S = 60.0, 20.0  # the paper scenario's whole 60 s paced (issue 13: no missed tick over 60 s)
QUICK_PACED_S, QUICK_LOCKSTEP_S = 10.0, 5.0
CONTROL_PERIOD_S = 0.01  # the paper scenario's control period (100 Hz)
GRAPH_NODES = ("recorder", "scene_publisher", "kinematic_cbf", "dynamic_cbf", "simulator", "composed")
PROGRESS = re.compile(r"\[run_graph\] t =\s*([0-9.]+)")
EXIT_CODES = re.compile(r"\[run_graph\] stopped after .* exit codes (\{.*\})")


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


def graph_process(cmd, timeout_s, on_line=None) -> tuple:
    """Run one run_graph command line to its end: (its exit code, {node: exit code} from its "exit codes"
    line, its output lines). on_line(proc, line) for each line as it comes. After timeout_s: SIGINT
    (run_graph then stops its graph), SIGKILL 30 s later."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    timer = threading.Timer(timeout_s, proc.send_signal, (signal.SIGINT,))
    timer.start()
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if on_line is not None:
                on_line(proc, line)
        code = proc.wait()
    finally:
        timer.cancel()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    nodes = {}
    for line in lines:
        m = EXIT_CODES.search(line)
        if m:
            with contextlib.suppress(ValueError, SyntaxError):
                nodes = ast.literal_eval(m.group(1))
    return code, nodes, lines


def report_failure(what, tmp, bag) -> None:
    """Print a failed run's exit codes and the last lines of its simulator's log (run_graph moves the logs
    into the bag: the simulator's one-line reason, e.g. a diverging plant, is there)."""
    tail = ""
    for name in ("simulator", "composed"):
        log = os.path.join(tmp, bag, "logs", f"{name}.log")
        if os.path.isfile(log):
            with open(log, errors="replace") as f:
                tail += "".join(f"  {name}: {line}" for line in f.readlines()[-3:])
    print(f"[bench_graph] {what}\n{tail}", end="" if tail else "\n", file=sys.stderr)


def bag_report(bag_dir, lines) -> tuple:
    """(arrays, report) of a run's bag, or (None, {}) with a line saying why (no bag, or a bag analyze could
    not read: a run that ended early)."""
    from uvms_analysis.bag_run import load_run

    if not os.path.isdir(bag_dir):
        print(f"[bench_graph] no bag {bag_dir}; run_graph said:\n{''.join(lines[-15:])}", file=sys.stderr)
        return None, {}
    try:
        arrays, _, rep = load_run(bag_dir)
    except Exception as exc:  # noqa: BLE001 - BagError, or a bag too short to analyse
        print(f"[bench_graph] {bag_dir} could not be analysed: {exc}", file=sys.stderr)
        return None, {}
    return arrays, rep


def paced_run(tmp, duration, bag="paced", *extra) -> dict:
    """CPU% per graph process over the steady part of a real-time run, and analyze's report of its bag. A
    failed run (non-zero exit: a node died, or the simulator stopped a diverging plant) is measured as far as
    it got: graph_exit_code and graph_node_exit_codes say what happened; what could not be measured is
    absent."""
    import psutil

    cmd = run_graph_cmd(tmp, bag, duration, *extra)
    snaps = []  # (wall, sim, cpu snapshot) at each progress line with sim time > 0

    def on_line(proc, line):
        m = PROGRESS.search(line)
        if m and float(m.group(1)) > 0.0:
            snaps.append((time.monotonic(), float(m.group(1)), cpu_snapshot(psutil.Process(proc.pid))))

    code, nodes, lines = graph_process(cmd, 3.0 * duration + 180.0, on_line)
    res = {"graph_paced_sim_s": float(duration), "graph_exit_code": code, "graph_node_exit_codes": nodes}
    if code != 0:
        report_failure(f"{' '.join(cmd[2:])}: exit {code}, node exit codes {nodes}", tmp, bag)
    if len(snaps) >= 2:
        (w0, s0, c0), (w1, s1, c1) = snaps[0], snaps[-1]
        window = w1 - w0
        res.update(graph_cpu_window_s=window, graph_cpu_sim_window_s=s1 - s0)
        total = cpu_s = 0.0
        for name in GRAPH_NODES:
            if name in c1 and name in c0:
                res[f"graph_cpu_percent_{name}"] = pct = 100.0 * (c1[name] - c0[name]) / window
                total += pct
                cpu_s += c1[name] - c0[name]
        res["graph_cpu_percent_total"] = total
        if s1 > s0:
            res["graph_cpu_s_per_sim_s"] = cpu_s / (s1 - s0)
    arrays, rep = bag_report(os.path.join(tmp, bag), lines)
    if arrays is not None:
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
        ("graph_delayed_cycles", "delayed_cycles"),
        ("graph_late_unflagged", "late_unflagged"),
        ("graph_actuation_delay_ms_p99", "actuation_delay_ms_p99"),
        ("graph_certified_fraction", "certified_fraction"),
    ):
        res[key] = rep.get(rep_key)
    res["graph_margin_s"] = (rep.get("uncertified_s_by_reason") or {}).get("margin")
    if rep.get("bounds_kept") is not None:
        res["graph_bounds_kept"] = float(rep["bounds_kept"])
    res["graph_verdict"] = verdict_label(rep) if rep else "n/a (not analysed)"
    return res


def verdict_label(rep) -> str:
    """The report's verdict label ("SAFE", "TIMING FAILURE", "UNSAFE, TIMING FAILURE", ...); an older
    analyze without one: SAFE / UNSAFE from its "safe"."""
    if "verdict" in rep:
        return str(rep["verdict"])
    return "SAFE" if rep.get("safe") else "UNSAFE"


def ticks_missed(stamp_ns, period_s=CONTROL_PERIOD_S) -> int:
    """Control ticks with no message in a series of header stamps (ns): each gap of more than 1.5 periods
    counts round(gap / period) - 1 (the controllers' own count, ControllerStatus.message)."""
    import numpy as np

    gaps = np.diff(np.asarray(stamp_ns, dtype=np.int64)) * 1e-9 / period_s
    return int(np.sum(np.where(gaps > 1.5, np.round(gaps) - 1.0, 0.0)))


def lockstep_run(tmp, duration, bag="lockstep", *extra) -> dict:
    """Sim s per wall s of an unpaced run (from its bag, also when run_graph exited non-zero) and its exit
    codes."""
    code, nodes, lines = graph_process(
        run_graph_cmd(tmp, bag, duration, "--lockstep", "--quiet", *extra), 600.0
    )
    res = {"lockstep_sim_s": float(duration), "lockstep_exit_code": code, "lockstep_node_exit_codes": nodes}
    if code != 0:
        report_failure(f"lockstep {bag}: exit {code}, node exit codes {nodes}", tmp, bag)
    arrays, _ = bag_report(os.path.join(tmp, bag), lines)
    if arrays is not None and len(arrays.tau.stamp_ns) >= 2:
        s, w = arrays.tau.stamp_ns, arrays.tau.log_ns
        res["lockstep_rtf"] = float((s[-1] - s[0]) / (w[-1] - w[0]))
    return res


def cpu_times_total() -> list:
    """The machine's CPU time counters (/proc/stat: user nice system idle iowait irq softirq steal)."""
    with open("/proc/stat") as f:
        return [int(v) for v in f.readline().split()[1:9]]


def steal_percent(before, after) -> float:
    """Steal time (the hypervisor running other guests) in % of all CPU time between two cpu_times_total()."""
    d = [b - a for a, b in zip(before, after)]
    return 100.0 * d[7] / max(sum(d), 1)


COMPOSED_KEYS = (  # paced_run's key -> the composed run's key
    ("graph_cpu_percent_total", "composed_cpu_percent_total"),
    ("graph_cpu_s_per_sim_s", "composed_cpu_s_per_sim_s"),
    ("graph_tau_max_gap_ms", "composed_tau_max_gap_ms"),
    ("graph_ticks_missed", "composed_ticks_missed"),
    ("e2e_latency_ms_p50", "composed_e2e_latency_ms_p50"),
    ("e2e_latency_ms_p99", "composed_e2e_latency_ms_p99"),
    ("graph_bounds_kept", "composed_bounds_kept"),
    ("graph_delayed_cycles", "composed_delayed_cycles"),
    ("graph_late_unflagged", "composed_late_unflagged"),
    ("graph_actuation_delay_ms_p99", "composed_actuation_delay_ms_p99"),
    ("graph_certified_fraction", "composed_certified_fraction"),
    ("graph_margin_s", "composed_margin_s"),
    ("graph_verdict", "composed_verdict"),
)


def run(quick: bool = False, verbose: bool = True) -> dict:
    """The four runs' keys (module docstring); graph_exit_codes: {run: {"run_graph": exit code, node: exit
    code, ...}}. Never raises for a failed run: what it could not measure is absent (None for analyze's)."""
    paced_s, lock_s = (QUICK_PACED_S, QUICK_LOCKSTEP_S) if quick else (PACED_S, LOCKSTEP_S)
    t0 = time.monotonic()
    stat0 = cpu_times_total()
    codes = {}

    def codes_of(name, r, prefix):
        codes[name] = {"run_graph": r.pop(f"{prefix}_exit_code"), **r.pop(f"{prefix}_node_exit_codes")}

    with tempfile.TemporaryDirectory(prefix="uvms_bench_graph_") as tmp:
        res = paced_run(tmp, paced_s)
        codes_of("paced", res, "graph")
        lock = lockstep_run(tmp, lock_s)
        codes_of("lockstep", lock, "lockstep")
        res.update(lock)
        # the same paced run with every node in one process (run_graph --composed)
        comp = paced_run(tmp, paced_s, "composed", "--composed")
        codes_of("composed", comp, "graph")
        for key, comp_key in COMPOSED_KEYS:
            res[comp_key] = comp.get(key)
        lock = lockstep_run(tmp, lock_s, "composed_lockstep", "--composed")
        codes_of("composed_lockstep", lock, "lockstep")
        res["composed_lockstep_rtf"] = lock.get("lockstep_rtf")
    res["graph_exit_codes"] = codes
    res["graph_runs_failed"] = sum(c["run_graph"] != 0 for c in codes.values())
    res["graph_bench_wall_s"] = time.monotonic() - t0
    res["graph_load_avg_1min"] = os.getloadavg()[0]
    res["graph_cpu_steal_percent"] = steal_percent(stat0, cpu_times_total())
    if verbose:
        print(summary(res, paced_s, lock_s))
    return res


def fmt(value, spec=".2f") -> str:
    """A number as spec, or n/a for a key the measured checkout does not report or a failed run did not
    give (None or absent)."""
    return "n/a" if value is None else format(value, spec)


def summary(r, paced_s, lock_s) -> str:
    """The printed summary of run()'s result r."""
    g = r.get
    nodes = ", ".join(
        f"{n} {r[f'graph_cpu_percent_{n}']:.1f}" for n in GRAPH_NODES if f"graph_cpu_percent_{n}" in r
    )
    failed = {k: v for k, v in r["graph_exit_codes"].items() if v["run_graph"] != 0}
    return (
        f"paced paper run {paced_s:g} s: graph CPU {fmt(g('graph_cpu_percent_total'), '.1f')} % of one core "
        f"over {fmt(g('graph_cpu_window_s'), '.1f')} s ({nodes}); tau max gap "
        f"{fmt(g('graph_tau_max_gap_ms'), '.1f')} ms wall, {fmt(g('graph_ticks_missed'), '.0f')} tick(s) "
        "missed; "
        f"e2e latency p50 {fmt(g('e2e_latency_ms_p50'))} ms, "
        f"p99 {fmt(g('e2e_latency_ms_p99'))} ms (of which the torque cycle's compute p50 "
        f"{fmt(g('torque_compute_ms_p50'))}, p99 {fmt(g('torque_compute_ms_p99'))} ms); verdict "
        f"{g('graph_verdict')} (bounds kept {fmt(g('graph_bounds_kept'), 'g')}, delayed cycles "
        f"{fmt(g('graph_delayed_cycles'), '.0f')}, late unflagged {fmt(g('graph_late_unflagged'), '.0f')}, "
        f"actuation delay p99 {fmt(g('graph_actuation_delay_ms_p99'))} ms)\n"
        f"lockstep paper run {lock_s:g} s: {fmt(g('lockstep_rtf'))} x real time\n"
        f"composed (one process) paced run {paced_s:g} s: CPU "
        f"{fmt(g('composed_cpu_percent_total'), '.1f')} % of one core; tau max gap "
        f"{fmt(g('composed_tau_max_gap_ms'), '.1f')} ms wall, "
        f"{fmt(g('composed_ticks_missed'), '.0f')} tick(s) missed; e2e latency p99 "
        f"{fmt(g('composed_e2e_latency_ms_p99'))} ms; verdict {g('composed_verdict')}; lockstep "
        f"{fmt(g('composed_lockstep_rtf'))} x real time\n"
        f"failed runs (non-zero exit codes): {failed or 'none'}\n"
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
