"""regress BAG: re-run the controller core offline over the recorded inputs and compare with the recording.

Each layer is re-run on its own recorded inputs, in recorded order (the core has state: force filter,
zeta_r_dot filter, velocity-error integral, warm-started QP), with one ControllerCore built exactly as
the nodes build it (uvms_cbf_control.closed_loop.build_system on the bag's scenario.yaml, ablation
switches from the first /uvms/controller_status):

  kinematic layer, one call per recorded /uvms/zeta_r:
      inputs: the /uvms/wrench sample whose header.stamp equals zeta_r.header.stamp (the node stamps its
      output with the wrench sample it used), /uvms/odom and /uvms/joint_states = newest with
      header.stamp <= that stamp; time t = newest /clock received (log time) before the zeta_r was
      logged (the node's sim clock at its tick; falls back to the header stamp without /clock).
      If the matching /uvms/kinematic_status says 'stale input', the wrench is NaN (the node's hold path).
      compared: recomputed zeta_r vs recorded zeta_r.
  torque layer, one call per recorded /uvms/tau:
      inputs: t = tau.header.stamp; the /uvms/wrench sample with header.stamp == tau.source_stamp;
      odom / joint_states newest with stamp <= source_stamp; the RECORDED zeta_r newest logged before the
      tau was logged (so a kinematic difference does not propagate into the tau comparison); the
      matching /uvms/controller_status message's 'stale zeta_r' / 'stale input' flags are replayed.
      compared: recomputed tau vs recorded tau.

Approximations (the recording does not hold them exactly): the node's receive order of the inputs is
taken from the bag log times, and the kinematic tick time from /clock.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .bagio import BagError, open_bag, time_to_ns

REQUIRED_TOPICS = ("/uvms/odom", "/uvms/joint_states", "/uvms/wrench", "/uvms/tau", "/uvms/zeta_r",
                   "/uvms/controller_status")


# ------------------------------------------------------------------------------ pure helpers

def newest_at_or_before(sorted_keys, query):
    """Index of the last element of sorted_keys <= each query value (-1 where none)."""
    return np.searchsorted(np.asarray(sorted_keys), np.asarray(query), side="right") - 1


def exact_or_newest(sorted_keys, query):
    """Index of an element equal to query if present, else the newest <= query (-1 if none).

    With equal keys the last one is used (same as newest_at_or_before)."""
    return newest_at_or_before(sorted_keys, query)


def diff_summary(recomputed, recorded, t_s, names=None) -> dict:
    """Largest |recomputed - recorded| overall, per column, and where (pure)."""
    a, b = np.asarray(recomputed, float), np.asarray(recorded, float)
    if a.size == 0:
        return {"cycles": 0, "max_abs_diff": None, "max_abs_diff_per_dof": {}, "worst_cycle": None,
                "worst_t_s": None, "nonfinite_cycles": 0}
    d = np.abs(a - b)
    both_nan = np.isnan(a) & np.isnan(b)
    d = np.where(both_nan, 0.0, d)
    bad = ~np.isfinite(d)
    d_f = np.where(bad, 0.0, d)
    worst = int(np.argmax(np.max(d_f, axis=1)))
    names = names or [str(i) for i in range(a.shape[1])]
    return {"cycles": int(a.shape[0]), "max_abs_diff": float(np.max(d_f)),
            "max_abs_diff_per_dof": {n: float(v) for n, v in zip(names, np.max(d_f, axis=0))},
            "worst_cycle": worst, "worst_t_s": float(t_s[worst]),
            "nonfinite_cycles": int(np.count_nonzero(np.any(bad, axis=1)))}


# ------------------------------------------------------------------------------------- core

def build_core(scenario_path, switches):
    """ControllerCore as the nodes build it. Raises BagError if the core or scenario is unusable."""
    try:
        from uvms_cbf_control.closed_loop import build_system
        from uvms_cbf_control.scenario import load_scenario
    except ImportError as exc:
        raise BagError(f"controller core not importable (uvms_cbf_control): {exc}") from exc
    try:
        sc = load_scenario(str(scenario_path))
    except Exception as exc:  # ScenarioError, OSError, YAML errors
        raise BagError(f"{scenario_path}: cannot load scenario ({type(exc).__name__}: {exc})") from exc
    try:
        return build_system(sc, switches).core
    except Exception as exc:
        raise BagError(f"{scenario_path}: cannot build the controller core ({type(exc).__name__}: {exc})") from exc


def _states(data):
    from uvms_cbf_control import msg_conversions as mc
    odom, js, w = data["/uvms/odom"], data["/uvms/joint_states"], data["/uvms/wrench"]
    o_ord = np.argsort(odom.stamp_ns, kind="stable")
    j_ord = np.argsort(js.stamp_ns, kind="stable")
    w_ord = np.argsort(w.stamp_ns, kind="stable")

    def vehicle(i):
        try:
            return mc.vehicle_from_odometry(odom.msgs[i])
        except mc.InputError:
            return None

    def arm(i):
        try:
            return mc.arm_from_joint_state(js.msgs[i])
        except mc.InputError:
            return None

    def wrench(i):
        try:
            return mc.wrench_from_msg(w.msgs[i])
        except mc.InputError:
            return None

    def at(stamp_ns):
        """(q, zeta, wrench_S) for a wrench stamp, or None when an input is missing/invalid."""
        iw = exact_or_newest(w.stamp_ns[w_ord], stamp_ns)
        io = newest_at_or_before(odom.stamp_ns[o_ord], stamp_ns)
        ij = newest_at_or_before(js.stamp_ns[j_ord], stamp_ns)
        if min(iw, io, ij) < 0:
            return None
        v, a, ws = vehicle(o_ord[io]), arm(j_ord[ij]), wrench(w_ord[iw])
        if v is None or a is None or ws is None:
            return None
        p_I, quat_IB, nu_B = v
        q_m, qdot_m = a
        return np.concatenate([p_I, quat_IB, q_m]), np.concatenate([nu_B, qdot_m]), ws

    return at


def _by_stamp(td, stamps_ns):
    """Message of td whose header stamp equals each stamp (first occurrence), or None."""
    first = {}
    for i, s in enumerate(td.stamp_ns.tolist()):
        first.setdefault(s, i)
    return [td.msgs[first[s]] if s in first else None for s in np.asarray(stamps_ns).tolist()]


def run_regression(bag, scenario_path=None, max_cycles=None, core=None) -> dict:
    """Re-run both layers (see module doc); returns the regression report dict."""
    data = bag.read(REQUIRED_TOPICS + ("/clock", "/uvms/kinematic_status"))
    cs = data["/uvms/controller_status"]
    m0 = cs.msgs[0]
    switches = {"kinematic_cbf": bool(m0.kinematic_cbf_enabled), "velocity_cbf": bool(m0.velocity_cbf_enabled),
                "energy_cbf": bool(m0.energy_cbf_enabled)}
    scenario_path = Path(scenario_path) if scenario_path else bag.scenario_path
    if not scenario_path.is_file():
        raise BagError(f"{scenario_path}: scenario file missing (regress needs the scenario the run used; "
                       "pass --scenario)")
    core = core or build_core(scenario_path, switches)
    at = _states(data)
    zr, tau = data["/uvms/zeta_r"], data["/uvms/tau"]
    clock = data.get("/clock")
    ks = data.get("/uvms/kinematic_status")
    n_k = len(zr) if max_cycles is None else min(len(zr), max_cycles)
    n_t = len(tau) if max_cycles is None else min(len(tau), max_cycles)

    # ---- kinematic layer
    ks_msgs = (ks.msgs if ks is not None and len(ks) == len(zr) else
               (_by_stamp(ks, zr.stamp_ns) if ks is not None else [None] * len(zr)))
    zr_rec = zr.field("zeta_r")
    k_new, k_rec, k_t, k_skipped = [], [], [], 0
    for i in range(n_k):
        st = at(int(zr.stamp_ns[i]))
        if st is None:
            k_skipped += 1
            continue
        q, zeta, w = st
        if ks_msgs[i] is not None and "stale input" in str(ks_msgs[i].message):
            w = w * np.nan
        if clock is not None and len(clock):
            ic = newest_at_or_before(clock.log_ns, zr.log_ns[i])
            t = clock.stamp_ns[ic] * 1e-9 if ic >= 0 else zr.stamp_ns[i] * 1e-9
        else:
            t = zr.stamp_ns[i] * 1e-9
        out = core.kinematic_step(float(t), q, zeta, w)
        k_new.append(np.asarray(out.zeta_r, float))
        k_rec.append(zr_rec[i])
        k_t.append(zr.stamp_ns[i] * 1e-9)

    # ---- torque layer
    cs_msgs = _by_stamp(cs, tau.stamp_ns)
    zr_dot_rec = zr.field("zeta_r_dot")
    tau_rec = tau.field("tau")
    t_new, t_rec, t_t, t_skipped, ok_mismatch = [], [], [], 0, 0
    for j in range(n_t):
        m = tau.msgs[j]
        st = at(time_to_ns(m.source_stamp))
        ir = newest_at_or_before(zr.log_ns, tau.log_ns[j])
        if st is None or ir < 0:
            t_skipped += 1
            continue
        q, zeta, w = st
        zeta_r, zeta_r_dot = zr_rec[ir], zr_dot_rec[ir]
        msg = str(cs_msgs[j].message) if cs_msgs[j] is not None else ""
        if "stale zeta_r" in msg:
            zeta_r, zeta_r_dot = np.zeros(10), np.zeros(10)
        if msg.startswith("stale input"):
            w = w * np.nan
        res = core.torque_step(tau.stamp_ns[j] * 1e-9, q, zeta, w,
                               SimpleNamespace(zeta_r=zeta_r, zeta_r_dot=zeta_r_dot))
        t_new.append(np.asarray(res.tau, float))
        t_rec.append(tau_rec[j])
        t_t.append(tau.stamp_ns[j] * 1e-9)
        if cs_msgs[j] is not None and bool(res.ok) != bool(cs_msgs[j].qp_ok):
            ok_mismatch += 1

    from uvms_cbf_control.msg_conversions import TAU_NAMES, ZETA_NAMES
    t_first = (min(int(zr.stamp_ns[0]), int(tau.stamp_ns[0]))) * 1e-9
    zeta_r_rep = diff_summary(np.array(k_new).reshape(-1, 10), np.array(k_rec).reshape(-1, 10),
                              np.array(k_t) - t_first, list(ZETA_NAMES))
    zeta_r_rep["skipped"] = k_skipped
    tau_rep = diff_summary(np.array(t_new).reshape(-1, 10), np.array(t_rec).reshape(-1, 10),
                           np.array(t_t) - t_first, list(TAU_NAMES))
    tau_rep["skipped"] = t_skipped
    tau_rep["qp_ok_mismatch"] = ok_mismatch
    return {"bag": str(bag.path), "scenario_file": str(scenario_path), "switches": switches,
            "tau": tau_rep, "zeta_r": zeta_r_rep,
            "max_abs_tau_diff": tau_rep["max_abs_diff"], "max_abs_zeta_r_diff": zeta_r_rep["max_abs_diff"]}


def summary_text(rep: dict, tol_tau: float, tol_zr: float) -> str:
    lines = [f"bag: {rep['bag']}   scenario: {rep['scenario_file']}   switches: {rep['switches']}"]
    for key, tol, unit in (("zeta_r", tol_zr, "m/s, rad/s"), ("tau", tol_tau, "N, N m")):
        r = rep[key]
        mx = r["max_abs_diff"]
        verdict = "n/a" if mx is None else ("OK" if mx <= tol else "DIFFERS")
        lines.append(f"{key:<7} cycles {r['cycles']:>6}  skipped {r['skipped']:>4}  max |recomputed - recorded| = "
                     f"{'n/a' if mx is None else f'{mx:.3e}'} ({unit}), tol {tol:g}: {verdict}")
        if mx is not None and mx > 0:
            worst = max(r["max_abs_diff_per_dof"].items(), key=lambda kv: kv[1])
            lines.append(f"        worst dof {worst[0]} at cycle {r['worst_cycle']} (t = {r['worst_t_s']:.3f} s)")
    if rep["tau"].get("qp_ok_mismatch"):
        lines.append(f"qp_ok differs in {rep['tau']['qp_ok_mismatch']} cycles")
    return "\n".join(lines)


def within_tolerance(rep, tol_tau, tol_zr) -> bool:
    vals = ((rep["max_abs_tau_diff"], tol_tau), (rep["max_abs_zeta_r_diff"], tol_zr))
    return all(v is not None and v <= t for v, t in vals) and not rep["tau"]["nonfinite_cycles"] \
        and not rep["zeta_r"]["nonfinite_cycles"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="regress",
        description="Re-run the controller core (uvms_cbf_control ControllerCore) offline over the inputs "
                    "recorded in a bag (odom, joint_states, wrench, zeta_r) and report the largest difference "
                    "between recomputed and recorded zeta_r and tau.",
        epilog="examples:\n  regress bags/20250101-120000_paper\n"
               "  regress bags/run --max-cycles 500 --tol-tau 1e-6 --json /tmp/regress.json\n"
               "exit codes: 0 within tolerance, 3 differences above tolerance, 1 unreadable bag / core or "
               "scenario unusable, 2 bad usage",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory recorded from the node graph")
    p.add_argument("--scenario", metavar="YAML", default=None, help="scenario file (default: BAG/scenario.yaml)")
    p.add_argument("--max-cycles", type=int, default=None, metavar="N", help="only the first N cycles of each layer")
    p.add_argument("--tol-tau", type=float, default=1e-6, metavar="X", help="tolerance on |tau diff| (default 1e-6)")
    p.add_argument("--tol-zeta-r", type=float, default=1e-9, metavar="X",
                   help="tolerance on |zeta_r diff| (default 1e-9)")
    p.add_argument("--json", metavar="PATH", default=None, help="also write the result as JSON")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.max_cycles is not None and args.max_cycles < 1:
        parser.error("--max-cycles must be >= 1")
    try:
        with open_bag(args.bag, required=REQUIRED_TOPICS) as bag:
            rep = run_regression(bag, args.scenario, args.max_cycles)
    except BagError as exc:
        print(f"regress: error: {exc}", file=sys.stderr)
        return 1
    rep["tol_tau"], rep["tol_zeta_r"] = args.tol_tau, args.tol_zeta_r
    rep["within_tolerance"] = within_tolerance(rep, args.tol_tau, args.tol_zeta_r)
    if args.json:
        tmp = Path(args.json).with_name(Path(args.json).name + ".tmp")
        tmp.write_text(json.dumps(rep, indent=2) + "\n")
        tmp.replace(args.json)
    if not args.quiet:
        print(summary_text(rep, args.tol_tau, args.tol_zeta_r))
    return 0 if rep["within_tolerance"] else 3


if __name__ == "__main__":
    sys.exit(main())
