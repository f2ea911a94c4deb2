"""Benchmark of the headless closed loop (a script, not a test).

    tools/with_env python bench/bench_headless.py

Runs uvms_headless.loop.run_headless on the paper scenario for 20 s of simulated time (plant at
1 kHz, both controller layers at 100 Hz, F/T sensor, recording; the scenario assembly included), three
times in this one single-threaded process, and reports the real-time factor RTF = simulated seconds per
wall-clock second: headless_rtf (median of the repeats), headless_rtf_min, headless_rtf_max.

cpu(sim_seconds) (run_all.py: the paced graph run's duration): one more run, the CPU seconds it costs
(time.process_time of this process, the scenario assembly included, ~0.03 s): headless_cpu_s,
headless_cpu_s_per_sim_s, headless_cpu_sim_s. The reference of run_all's graph_cpu_ratio.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(HERE, "..", "ros2_ws", "src")
for pkg in ("uvms_model", "uvms_cbf_control", "uvms_scenario", "uvms_headless"):
    p = os.path.abspath(os.path.join(SRC, pkg))
    if p not in sys.path:
        sys.path.insert(0, p)

from uvms_headless.loop import run_headless  # noqa: E402
from uvms_scenario.scenario import load_scenario  # noqa: E402

SCENARIO_FILE = os.path.abspath(os.path.join(SRC, "uvms_scenario", "scenarios", "paper.yaml"))


def run(sim_seconds: float = 20.0, repeats: int = 3, verbose: bool = True) -> dict:
    scenario = load_scenario(SCENARIO_FILE)
    rtf = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_headless(scenario, duration=sim_seconds)
        rtf.append(sim_seconds / (time.perf_counter() - t0))
    res = dict(
        headless_rtf=float(statistics.median(rtf)),
        headless_rtf_min=float(min(rtf)),
        headless_rtf_max=float(max(rtf)),
        headless_sim_seconds=float(sim_seconds),
        headless_repeats=float(repeats),
    )
    if verbose:
        lo, hi = res["headless_rtf_min"], res["headless_rtf_max"]
        print(
            f"headless paper scenario, {sim_seconds:g} s simulated x {repeats}: RTF median "
            f"{res['headless_rtf']:.2f} (min {lo:.2f}, max {hi:.2f})"
        )
    return res


def cpu(sim_seconds: float) -> dict:
    """CPU seconds of one headless closed loop over sim_seconds (this process's time.process_time)."""
    scenario = load_scenario(SCENARIO_FILE)
    t0 = time.process_time()
    run_headless(scenario, duration=sim_seconds)
    cpu_s = time.process_time() - t0
    return dict(
        headless_cpu_s=cpu_s,
        headless_cpu_s_per_sim_s=cpu_s / sim_seconds,
        headless_cpu_sim_s=float(sim_seconds),
    )


if __name__ == "__main__":
    run()
    c = cpu(20.0)
    print(
        f"headless CPU: {c['headless_cpu_s']:.2f} s for {c['headless_cpu_sim_s']:g} s simulated "
        f"({c['headless_cpu_s_per_sim_s']:.3f} CPU s per sim s)"
    )
