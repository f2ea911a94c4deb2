"""Issue 13: the paper scenario as a real-time paced node graph (not lockstep: the controllers run on their
100 Hz timers on /clock) while an artificial CPU hog, one pure-Python busy loop per core at normal
priority, keeps the 2-core machine busy for the whole run.

Under the hog both controllers miss ticks: the recorded header stamps of /uvms/tau (and of the
kinematic layer's status) show gaps of 20 ms up to a few hundred ms. The check, from the bag: every gap
between consecutive stamps larger than one period (10 ms + 1 ns) is flagged by the graph itself,
exactly: the status of the cycle after the gap says how many ticks were missed before it ("N tick(s)
missed" in its message), no cycle without a gap says so, and the node's /diagnostics count the same
missed ticks (ticks_missed_total, checked against the bag between snapshots) and WARN (ticks_missed) in
every window that had some. The simulator's slips (SimStatus.message "sim time slipped N time(s)") are
no such flag: the simulator slips when IT is behind, while a controller also misses ticks when it is
descheduled itself, or when /clock comes in a burst (up to MAX_LAG_S = 20 ms of sim time is caught up
without a slip); in the 8 measured runs 0-49 % of the tau gaps had a slip around them (one run: 19 gaps,
0 slips). Before the controllers counted missed ticks, a cycle after a gap said status OK, message "ok"
(only its `period` field was 20-90 ms) and many diagnostics windows with gaps were OK.

Beside 1 and beside 2 hogs, the default (robust) controller must keep the task's bounds (bounds_kept:
contact, force limits, every error inside its bound, |xi| < 1), the plant must stay finite (the simulator
exits 0), every cycle beyond the designed delay must be DELAYED and flagged DELAY, and every command that
started later than its cycle assumed must be flagged by a later cycle (late_unflagged == 0, derivation note
D32). The verdict may be TIMING FAILURE (the machine did not keep the deadlines; the cycles say so) but never
UNSAFE. Before the delay compensation the same run crashed the robot into the wall (2 hogs, 15 s: contact
lost in 1,074 samples, force 47.6 N, max_xi 541) or the simulator stopped with a non-finite state.

The checking logic is pure (missed_ticks, unflagged_tick_gaps, diagnostics_mismatches) and is shown to
fail on constructed series (the test_the_check_reports_* tests).
"""

import contextlib
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from graph_harness import diagnostics_of, key_values, log_text, read_bag, start_graph, wait_for_exit

from uvms_cbf_control.status import ControlStatus, Uncertified
from uvms_ros_common.diagnostic_levels import Level

DURATION_S = 30.0  # sim s; the run takes 40-50 s wall beside the hogs (start-up included)
PERIOD_NS = 10_000_000  # the paper scenario's controller rate, 100 Hz
TOL_NS = 1
MISSED = re.compile(r"(\d+) tick\(s\) missed")
SLIPPED = re.compile(r"sim time slipped (\d+) time")
# One busy loop per core. It also ends by itself when its parent (pytest) is gone, so not even a
# pytest killed with SIGKILL leaves a hog behind (the finally block kills them otherwise).
HOG_CODE = (
    "import os\nparent = os.getppid()\nwhile os.getppid() == parent:\n"
    "    for _ in range(100_000):\n        pass\n"
)


# ---------------------------------------------------------------------------- the check (pure)
def missed_ticks(stamps_ns, period_ns=PERIOD_NS, tol_ns=TOL_NS):
    """Ticks missed before each tick (0 for the first): a gap to the previous stamp longer than one
    period + tol_ns is round(gap / period) - 1 missed ticks (at least 1); a stamp not after the previous
    one is -1."""
    t = np.asarray(stamps_ns, dtype=np.int64)
    d = np.diff(t)
    out = np.zeros(t.size, dtype=np.int64)
    gap = d > period_ns + tol_ns
    out[1:][gap] = np.maximum(1, (d[gap] + period_ns // 2) // period_ns - 1)
    out[1:][d <= 0] = -1
    return out


def unflagged_tick_gaps(stamps_ns, reported, period_ns=PERIOD_NS, tol_ns=TOL_NS):
    """Violations [(stamp before, stamp, missed, reported)]: a tick after a gap that does not report exactly
    the ticks missed before it, a tick that reports missed ticks without a gap, and a stamp that does not
    increase (missed = -1). ``reported``: the ticks the graph says were missed before each tick."""
    t = np.asarray(stamps_ns, dtype=np.int64)
    missed = missed_ticks(t, period_ns, tol_ns)
    rep = np.asarray(reported, dtype=np.int64)
    bad = np.nonzero(missed != rep)[0]
    return [(int(t[i - 1]) if i else None, int(t[i]), int(missed[i]), int(rep[i])) for i in bad]


def diagnostics_mismatches(snapshots, missed):
    """Violations [(cycles_total, ticks_missed_total, expected)]: diagnostics snapshots (cycles_total,
    ticks_missed_total), in publish order, whose missed-tick count did not grow by the ticks missed
    before the cycles computed since the previous snapshot (``missed``: per cycle, cycle k = k-th tick).
    Snapshots from before the first cycle are skipped (ticks missed while waiting for inputs)."""
    cum = np.concatenate([[0], np.cumsum(np.maximum(np.asarray(missed, dtype=np.int64), 0))])
    snaps = [(int(c), int(m)) for c, m in snapshots if int(c) > 0]
    out = []
    for (c0, m0), (c1, m1) in zip(snaps, snaps[1:]):
        expected = m0 + int(cum[min(c1, len(missed))] - cum[min(c0, len(missed))])
        if m1 != expected or c1 > len(missed):
            out.append((c1, m1, expected))
    return out


def test_the_check_reports_an_unflagged_gap_a_false_flag_and_a_repeated_stamp():
    t = [k * PERIOD_NS for k in (1, 2, 3, 5, 6, 9, 10)]  # ticks 4, 7 and 8 missed
    assert list(missed_ticks(t)) == [0, 0, 0, 1, 0, 2, 0]
    assert unflagged_tick_gaps(t, [0, 0, 0, 1, 0, 2, 0]) == []
    # the ablation: the graph did not flag the 2-tick gap before t = 90 ms -> reported
    assert unflagged_tick_gaps(t, [0, 0, 0, 1, 0, 0, 0]) == [(6 * PERIOD_NS, 9 * PERIOD_NS, 2, 0)]
    assert unflagged_tick_gaps(t, [0, 0, 0, 1, 0, 1, 0]) == [(6 * PERIOD_NS, 9 * PERIOD_NS, 2, 1)]
    assert unflagged_tick_gaps(t, [0, 1, 0, 1, 0, 2, 0]) == [(1 * PERIOD_NS, 2 * PERIOD_NS, 0, 1)]
    # one period + 1 ns (the tolerance) is no gap, one period + 2 ns is; a repeated stamp is a violation
    assert list(missed_ticks([0, PERIOD_NS + 1, 2 * PERIOD_NS + 3])) == [0, 0, 1]
    assert unflagged_tick_gaps([0, PERIOD_NS, PERIOD_NS], [0, 0, 0]) == [(PERIOD_NS, PERIOD_NS, -1, 0)]


def test_the_check_reports_diagnostics_that_missed_a_tick():
    missed = [0, 0, 0, 1, 0, 2, 0]
    assert diagnostics_mismatches([(0, 5), (2, 5), (4, 6), (7, 8)], missed) == []
    assert diagnostics_mismatches([(2, 5), (4, 6), (7, 6)], missed) == [(7, 6, 8)]
    assert diagnostics_mismatches([(2, 0), (4, 0)], missed) == [(4, 0, 1)]


# ---------------------------------------------------------------------------- the hog
@contextlib.contextmanager
def cpu_hogs(n):
    """``n`` busy-looping Python processes at normal priority while the block runs; killed afterwards."""
    procs = []
    try:
        for _ in range(n):
            procs.append(subprocess.Popen([sys.executable, "-c", HOG_CODE]))
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def cpu_seconds(pid):
    ticks = os.sysconf("SC_CLK_TCK")
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / ticks


def _ns(t):
    return t.sec * 1_000_000_000 + t.nanosec


def _reported(message):
    m = MISSED.search(message)
    return int(m.group(1)) if m else 0


def _slips(message):
    m = SLIPPED.search(message)
    return int(m.group(1)) if m else 0


# ---------------------------------------------------------------------------- the run
@pytest.mark.parametrize("n_hogs", [1, 2])
def test_paced_graph_beside_cpu_hogs_keeps_its_bounds_and_flags_every_late_cycle(ros_env, tmp_path, n_hogs):
    from uvms_analysis.bag_run import load_run

    with cpu_hogs(n_hogs) as hogs:
        time.sleep(0.5)
        hog_cpu0, wall0 = [cpu_seconds(p.pid) for p in hogs], time.monotonic()
        graph, bag = start_graph(ros_env, tmp_path, "paper", DURATION_S, lockstep=False)
        try:
            sim_code = wait_for_exit(graph, "simulator", timeout=DURATION_S * 5 + 60)
            hogs_alive = [p.poll() is None for p in hogs]
            hog_share = [
                (cpu_seconds(p.pid) - c) / (time.monotonic() - wall0) for p, c in zip(hogs, hog_cpu0)
            ]
        finally:
            codes = graph.stop_all()
    assert sim_code == 0 and codes["recorder"] == 0, (
        f"{codes}; logs in {tmp_path}; the simulator's last lines:\n"
        + "\n".join(log_text(tmp_path, "simulator").splitlines()[-25:])
    )
    assert all(hogs_alive) and all(0.1 < s <= 1.05 for s in hog_share), (hogs_alive, hog_share)

    topics = read_bag(bag)
    sim = [m for _, m in topics["/uvms/sim_status"]]
    sim_t = np.array([_ns(m.header.stamp) for m in sim], dtype=np.int64)
    sim_slips = np.maximum.accumulate([_slips(m.message) for m in sim])  # the last (finished) omits it

    def slipped_around(t0, t1):  # the sim slipped between its last status before t0 and its first after t1
        a = sim_slips[max(0, np.searchsorted(sim_t, t0, "right") - 1)]
        return sim_slips[min(len(sim_t) - 1, np.searchsorted(sim_t, t1, "left"))] > a

    layers = {}
    for layer, topic, node in (
        ("torque", "/uvms/controller_status", "/uvms/dynamic_cbf"),
        ("kinematic", "/uvms/kinematic_status", "/uvms/kinematic_cbf"),
    ):
        status = [m for _, m in topics[topic]]
        # every cycle's status in the bag, in order (cycle k is the k-th), stamped with its tick
        assert [m.cycle for m in status] == list(range(len(status))), f"a {layer} status is missing"
        t = np.array([_ns(m.header.stamp) for m in status], dtype=np.int64)
        missed = missed_ticks(t)
        gaps = np.nonzero(missed > 0)[0]
        diag = [(s, key_values(s)) for _, s in diagnostics_of(topics["/diagnostics"], node)]
        layers[layer] = {
            "status": status,
            "t": t,
            "missed": missed,
            "gaps": gaps,
            "reported": [_reported(m.message) for m in status],
            "diag": diag,
            "snapshots": [(v["cycles_total"], v.get("ticks_missed_total", 0)) for _, v in diag],
            "warned": [(s.level, s.message) for s, v in diag if int(v.get("ticks_missed_in_window", 0)) > 0],
            "by_slip": sum(1 for i in gaps if slipped_around(t[i - 1], t[i])),
        }
    torque = layers["torque"]
    tau = topics["/uvms/tau"]
    tau_log = np.array([log for log, _ in tau], dtype=np.int64)
    assert [_ns(m.header.stamp) for _, m in tau] == torque["t"].tolist()  # one status per tau

    _, _, rep = load_run(bag)
    t = torque["t"]
    rtf = (t[-1] - t[0]) / (tau_log[-1] - tau_log[0])
    summary = (
        f"{n_hogs} hogs at {', '.join(f'{100 * s:.0f} %' for s in hog_share)} of a core; sim/wall {rtf:.2f} "
        f"over the {len(t)} tau; sim slips {int(sim_slips[-1])}; "
        + "; ".join(
            f"{name}: {len(v['gaps'])} gaps, {int(v['missed'][v['gaps']].sum())} ticks missed, "
            f"{int(np.sum(v['reported']))} reported, {v['by_slip']} gaps with a sim slip, largest gap "
            f"{np.diff(v['t']).max() * 1e-6:.0f} ms sim"
            for name, v in layers.items()
        )
        + f"; analyze tau_max_gap_ms {rep['tau_max_gap_ms']:.0f}, tau_max_gap_ms_wall "
        f"{rep['tau_max_gap_ms_wall']:.1f}, e2e latency p50 {rep['e2e_latency_ms_p50']:.2f} ms, p99 "
        f"{rep['e2e_latency_ms_p99']:.2f} ms; "
        f"actuation delay p50 {rep['actuation_delay_ms_p50']} ms, p99 {rep['actuation_delay_ms_p99']} ms; "
        f"{rep['delayed_cycles']} cycles delayed, {rep['late_applications']} late starts "
        f"({rep['late_unflagged']} unflagged); certified {rep['certified_fraction']:.3f}; "
        f"{rep['verdict']}: {'; '.join(rep['unsafe_reasons'])}"
    )
    print("\n[cpu hog] " + summary)

    for name, v in layers.items():
        # every gap is flagged by the node that missed the ticks, with their number; no false flag
        violations = unflagged_tick_gaps(v["t"], v["reported"])
        assert not violations, (
            f"{name}: {len(violations)} tick gap(s) not flagged (stamp before, stamp, missed, reported): "
            f"{violations[:20]}; {summary}"
        )
        # ... and on /diagnostics: the counts agree with the bag, and a window with missed ticks warns
        mismatches = diagnostics_mismatches(v["snapshots"], v["missed"])
        assert len(v["snapshots"]) >= 5 and not mismatches, (name, mismatches, summary)
        assert all(lvl >= Level.WARN and "ticks_missed" in msg for lvl, msg in v["warned"]), v["warned"]
        assert len(v["warned"]) > 0 or len(v["gaps"]) == 0, name

    # the bounds kept, the delayed cycles flagged, every late start flagged, never UNSAFE (module docstring)
    assert rep["bounds_kept"], summary
    delayed = [m for m in torque["status"] if m.status == ControlStatus.DELAYED]
    assert all(m.uncertified & Uncertified.DELAY and not m.certified for m in delayed), summary
    assert rep["late_applications"] is not None and rep["late_unflagged"] == 0, summary
    assert rep["verdict"] in ("SAFE", "TIMING FAILURE"), summary
