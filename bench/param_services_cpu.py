"""CPU cost of the nodes' parameter services (on by default; parameter_services:=false /
run_graph --no-parameter-services switch them off), measured two ways, services on and off alternating,
REPEATS times each; user+system CPU from psutil cpu_times:

  idle   one kinematic_cbf node alone (no inputs: it spins its timers, as a node waiting for its graph),
         CPU over WINDOW_S wall s after start-up, in % of one core;
  graph  the paper graph paced at real time (run_graph --lockstep --real-time-factor 1: what it computes
         does not depend on the machine's load), each node's CPU over WINDOW_S wall s of steady running,
         divided by the sim time the window covered (from the bag's sim_status), in % of one core at RTF 1
         (so a loaded machine that slows sim time down does not lower the number).

    tools/with_env python bench/param_services_cpu.py [REPEATS]
Prints one line per run and the mean per mode. Not part of `make bench`.
"""

import os
import subprocess
import sys
import tempfile
import time

import psutil

from uvms_analysis.bagio import open_bag
from uvms_bringup.domain import exclusive_domain, isolated_env
from uvms_bringup.run_graph import executable

NODES = ("simulator", "kinematic_cbf", "dynamic_cbf", "recorder")
SETTLE_S = 10.0  # wall s after start: imports, model, handshake and 2 s settling are over
WINDOW_S = 20.0


def cpu_s(proc):
    t = proc.cpu_times()
    return t.user + t.system


def idle_run(services):
    with exclusive_domain() as domain:
        cmd = [executable("uvms_cbf_control", "kinematic_cbf"), "--ros-args"]
        cmd += [] if services else ["-p", "parameter_services:=false"]
        node = subprocess.Popen(
            cmd, env=isolated_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT
        )
        proc = psutil.Process(node.pid)
        time.sleep(SETTLE_S)
        start = cpu_s(proc)
        time.sleep(WINDOW_S)
        share = round(100.0 * (cpu_s(proc) - start) / WINDOW_S, 2)
        node.send_signal(subprocess.signal.SIGINT)
        node.wait(30)
    return {"kinematic_cbf": share}


def graph_run(services):
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "uvms_bringup.run_graph", "--duration", str(SETTLE_S + WINDOW_S)]
        cmd += ["--output-dir", out, "--bag-name", "bag", "--quiet", "--lockstep", "--real-time-factor", "1"]
        cmd += [] if services else ["--no-parameter-services"]
        run = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        time.sleep(SETTLE_S)
        procs = {c.name(): c for c in psutil.Process(run.pid).children(recursive=True) if c.name() in NODES}
        start = {n: cpu_s(p) for n, p in procs.items()}
        t0 = time.time_ns()
        time.sleep(WINDOW_S)
        used = {n: cpu_s(p) - start[n] for n, p in procs.items()}
        t1 = time.time_ns()
        if run.wait(timeout=120) != 0:
            return None
        with open_bag(f"{out}/bag") as bag:
            status = bag.read(["sim_status"])["sim_status"]
        inside = (status.log_ns >= t0) & (status.log_ns <= t1)
        sim_s = float(status.stamp_ns[inside].max() - status.stamp_ns[inside].min()) * 1e-9
    return {n: round(100.0 * c / sim_s, 1) for n, c in used.items()} | {"sim_s": round(sim_s, 1)}


def main(repeats):
    for mode, run in (("idle", idle_run), ("graph", graph_run)):
        results = {True: [], False: []}
        for _ in range(repeats):
            for services in (True, False):
                share = run(services)
                print(
                    f"{mode} services {'on ' if services else 'off'}: {share} (load {os.getloadavg()[0]:.1f})"
                )
                if share is not None:
                    results[services].append(share)
        for services, runs in results.items():
            keys = [k for k in runs[0] if k != "sim_s"] if runs else []
            mean = {k: round(sum(r[k] for r in runs) / len(runs), 2) for k in keys}
            print(
                f"{mode} mean, services {'on ' if services else 'off'} ({len(runs)} runs): {mean}", flush=True
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 2))
