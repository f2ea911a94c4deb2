"""regress BAG: re-run the controller core offline over the recorded inputs and compare with the recording.

Each layer is re-run on exactly the inputs it used, in recorded order (the core has state: force
filter, zeta_r_dot filter, velocity-error integral, warm-started QP), with one ControllerCore built as
the nodes build it (uvms_cbf_control.core.ControllerCore on the assembly of the bag's scenario.yaml,
ablation switches and stale_timeout from the first /uvms/controller_status). The nodes name their
inputs in their status messages, so nothing is guessed:

  kinematic layer, one call per /uvms/kinematic_status (one per published zeta_r, same header.stamp):
      t = header.stamp (the tick); /uvms/odom, /uvms/joint_states, /uvms/wrench = the samples whose
      header.stamp equals odom_stamp / joints_stamp / wrench_stamp; the state age is t minus the oldest
      of those stamps, and the core decides freshness from it as the node's core did. Compared:
      recomputed vs recorded zeta_r, and the recomputed decision (status) vs the recorded one.
  torque layer, one call per /uvms/controller_status (one per published tau, same header.stamp):
      t = header.stamp; odom / joint_states / wrench by their stamps as above; the RECORDED zeta_r whose
      header.stamp equals reference_stamp (so a kinematic difference does not propagate into the tau
      comparison), its age t - reference_stamp. Compared: recomputed vs recorded tau and status.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from uvms_cbf_control.core import DEFAULT_STALE_TIMEOUT_S, ControllerCore
from uvms_cbf_control.switches import Switches
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario
from uvms_scenario.schema import ScenarioError

from .bagio import BagError, open_bag, time_to_ns

REQUIRED_TOPICS = (
    topics.ODOM,
    topics.JOINT_STATES,
    topics.WRENCH,
    topics.TAU,
    topics.ZETA_R,
    topics.CONTROLLER_STATUS,
    topics.KINEMATIC_STATUS,
)


# ------------------------------------------------------------------------------ pure helpers


def diff_summary(recomputed, recorded, t_s, names=None) -> dict:
    """Largest |recomputed - recorded| overall, per column, and where (pure)."""
    a, b = np.asarray(recomputed, float), np.asarray(recorded, float)
    if a.size == 0:
        return {
            "cycles": 0,
            "max_abs_diff": None,
            "max_abs_diff_per_dof": {},
            "worst_cycle": None,
            "worst_t_s": None,
            "nonfinite_cycles": 0,
        }
    d = np.abs(a - b)
    both_nan = np.isnan(a) & np.isnan(b)
    d = np.where(both_nan, 0.0, d)
    bad = ~np.isfinite(d)
    d_f = np.where(bad, 0.0, d)
    worst = int(np.argmax(np.max(d_f, axis=1)))
    names = names or [str(i) for i in range(a.shape[1])]
    return {
        "cycles": int(a.shape[0]),
        "max_abs_diff": float(np.max(d_f)),
        "max_abs_diff_per_dof": {n: float(v) for n, v in zip(names, np.max(d_f, axis=0))},
        "worst_cycle": worst,
        "worst_t_s": float(t_s[worst]),
        "nonfinite_cycles": int(np.count_nonzero(np.any(bad, axis=1))),
    }


# ------------------------------------------------------------------------------------- core


def build_core(scenario_path, switches, stale_timeout_s=DEFAULT_STALE_TIMEOUT_S):
    """ControllerCore as the nodes build it. Raises ScenarioError (one line) if the scenario is invalid,
    BagError if the core cannot be built."""
    sc = load_scenario(str(scenario_path))
    asm = assemble(sc)
    try:
        return ControllerCore(asm, Switches.of(switches), stale_timeout_s=stale_timeout_s)
    except Exception as exc:
        raise BagError(
            f"{scenario_path}: cannot build the controller core ({type(exc).__name__}: {exc})"
        ) from exc


def _index_by_stamp(td, convert):
    """{header stamp ns: converted value} using, per stamp, the first message that converts (a bag of
    a fault test also holds injected invalid messages, which convert() rejects)."""
    out = {}
    for stamp_ns, msg in zip(td.stamp_ns.tolist(), td.msgs):
        if stamp_ns in out:
            continue
        try:
            out[stamp_ns] = convert(msg)
        except mc.InputError:
            pass
    return out


def _inputs(data):
    """Function status -> (q, zeta, wrench_S, state_age_s) or None (inputs named by the status' stamps)."""
    odom = _index_by_stamp(data[topics.ODOM], mc.vehicle_from_odometry)
    joints = _index_by_stamp(data[topics.JOINT_STATES], mc.arm_from_joint_state)
    wrench = _index_by_stamp(data[topics.WRENCH], mc.wrench_from_msg)

    def at(status):
        v = odom.get(time_to_ns(status.odom_stamp))
        a = joints.get(time_to_ns(status.joints_stamp))
        w = wrench.get(time_to_ns(status.wrench_stamp))
        if v is None or a is None or w is None:
            return None
        p_I, quat_IB, nu_B = v
        q_m, qdot_m = a
        oldest = min(
            mc.stamp_to_ns(status.odom_stamp),
            mc.stamp_to_ns(status.joints_stamp),
            mc.stamp_to_ns(status.wrench_stamp),
        )
        age = mc.age_s(mc.stamp_to_ns(status.header.stamp), oldest)
        return np.concatenate([p_I, quat_IB, q_m]), np.concatenate([nu_B, qdot_m]), w, age

    return at


def run_regression(bag, scenario_path=None, max_cycles=None, core=None) -> dict:
    """Re-run both layers (see module doc); returns the regression report dict."""
    data = bag.read(REQUIRED_TOPICS)
    cs = data[topics.CONTROLLER_STATUS]
    m0 = cs.msgs[0]
    switches = {
        "kinematic_cbf": bool(m0.kinematic_cbf_enabled),
        "velocity_cbf": bool(m0.velocity_cbf_enabled),
        "energy_cbf": bool(m0.energy_cbf_enabled),
    }
    stale_timeout = float(getattr(m0, "stale_timeout", DEFAULT_STALE_TIMEOUT_S))  # older bags: default
    scenario_path = Path(scenario_path) if scenario_path else bag.scenario_path
    if not scenario_path.is_file():
        raise BagError(
            f"{scenario_path}: scenario file missing (regress needs the scenario the run used; "
            "pass --scenario)"
        )
    core = core or build_core(scenario_path, switches, stale_timeout)
    at = _inputs(data)
    zr, tau, ks = data[topics.ZETA_R], data[topics.TAU], data[topics.KINEMATIC_STATUS]
    zr_by_stamp = {s_: i for i, s_ in reversed(list(enumerate(zr.stamp_ns.tolist())))}
    tau_by_stamp = {s_: i for i, s_ in reversed(list(enumerate(tau.stamp_ns.tolist())))}
    n_k = len(ks) if max_cycles is None else min(len(ks), max_cycles)
    n_t = len(cs) if max_cycles is None else min(len(cs), max_cycles)

    # ---- kinematic layer: one call per kinematic tick, in order
    zr_rec, zr_dot_rec = zr.field("zeta_r"), zr.field("zeta_r_dot")
    k_new, k_rec, k_t, k_skipped, k_status_mismatch = [], [], [], 0, 0
    for i in range(n_k):
        m = ks.msgs[i]
        st = at(m)
        ir = zr_by_stamp.get(int(ks.stamp_ns[i]))
        if st is None or ir is None:
            k_skipped += 1
            continue
        q, zeta, w, age = st
        out = core.kinematic_step(ks.stamp_ns[i] * 1e-9, q, zeta, w, age)
        if int(out.status) != int(getattr(m, "status", out.status)):
            k_status_mismatch += 1
        k_new.append(np.asarray(out.zeta_r, float))
        k_rec.append(zr_rec[ir])
        k_t.append(ks.stamp_ns[i] * 1e-9)

    # ---- torque layer: one call per torque tick, in order
    tau_rec = tau.field("tau")
    t_new, t_rec, t_t, t_skipped, ok_mismatch, t_status_mismatch = [], [], [], 0, 0, 0
    for j in range(n_t):
        m = cs.msgs[j]
        st = at(m)
        ir = zr_by_stamp.get(time_to_ns(m.reference_stamp))
        it = tau_by_stamp.get(int(cs.stamp_ns[j]))
        if st is None or ir is None or it is None:
            t_skipped += 1
            continue
        q, zeta, w, age = st
        t_s = cs.stamp_ns[j] * 1e-9
        reference_age = mc.age_s(mc.stamp_to_ns(m.header.stamp), mc.stamp_to_ns(m.reference_stamp))
        res = core.torque_step(
            t_s, q, zeta, w, zr_rec[ir], zr_dot_rec[ir], state_age_s=age, reference_age_s=reference_age
        )
        if int(res.status) != int(getattr(m, "status", res.status)):
            t_status_mismatch += 1
        t_new.append(np.asarray(res.tau, float))
        t_rec.append(tau_rec[it])
        t_t.append(cs.stamp_ns[j] * 1e-9)
        if bool(res.ok) != bool(m.qp_ok):
            ok_mismatch += 1

    # A replay reproduces the core's internal state only from the node's first cycle on, gap-free.
    warnings = []
    for label, td in (("kinematic_status", ks), ("controller_status", cs)):
        cyc = [int(getattr(m, "cycle", -1)) for m in td.msgs]
        if cyc and cyc[0] > 0:
            warnings.append(
                f"{label}: the recording starts at the node's cycle {cyc[0]}, not 0: its "
                "internal state (filters, integral, warm start) was not recorded"
            )
        gaps = sum(1 for a, b in zip(cyc, cyc[1:]) if b != a + 1)
        if gaps:
            warnings.append(f"{label}: {gaps} gap(s) in the cycle count (messages missing)")
    t_first = (min(int(zr.stamp_ns[0]), int(tau.stamp_ns[0]))) * 1e-9
    zeta_r_rep = diff_summary(
        np.array(k_new).reshape(-1, 10),
        np.array(k_rec).reshape(-1, 10),
        np.array(k_t) - t_first,
        list(mc.ZETA_NAMES),
    )
    zeta_r_rep["skipped"] = k_skipped
    zeta_r_rep["status_mismatch"] = k_status_mismatch
    tau_rep = diff_summary(
        np.array(t_new).reshape(-1, 10),
        np.array(t_rec).reshape(-1, 10),
        np.array(t_t) - t_first,
        list(mc.TAU_NAMES),
    )
    tau_rep["skipped"] = t_skipped
    tau_rep["status_mismatch"] = t_status_mismatch
    tau_rep["qp_ok_mismatch"] = ok_mismatch
    return {
        "bag": str(bag.path),
        "scenario_file": str(scenario_path),
        "switches": switches,
        "warnings": warnings,
        "tau": tau_rep,
        "zeta_r": zeta_r_rep,
        "max_abs_tau_diff": tau_rep["max_abs_diff"],
        "max_abs_zeta_r_diff": zeta_r_rep["max_abs_diff"],
    }


def summary_text(rep: dict, tol_tau: float, tol_zr: float) -> str:
    lines = [f"bag: {rep['bag']}   scenario: {rep['scenario_file']}   switches: {rep['switches']}"]
    lines += [f"warning: {w}" for w in rep.get("warnings", [])]
    for key, tol, unit in (("zeta_r", tol_zr, "m/s, rad/s"), ("tau", tol_tau, "N, N m")):
        r = rep[key]
        mx = r["max_abs_diff"]
        verdict = "n/a" if mx is None else ("OK" if mx <= tol else "DIFFERS")
        lines.append(
            f"{key:<7} cycles {r['cycles']:>6}  skipped {r['skipped']:>4}  max |recomputed - recorded| = "
            f"{'n/a' if mx is None else f'{mx:.3e}'} ({unit}), tol {tol:g}: {verdict}"
        )
        if mx is not None and mx > 0:
            worst = max(r["max_abs_diff_per_dof"].items(), key=lambda kv: kv[1])
            lines.append(
                f"        worst dof {worst[0]} at cycle {r['worst_cycle']} (t = {r['worst_t_s']:.3f} s)"
            )
    if rep["tau"].get("qp_ok_mismatch"):
        lines.append(f"qp_ok differs in {rep['tau']['qp_ok_mismatch']} cycles")
    for key in ("zeta_r", "tau"):
        if rep[key].get("status_mismatch"):
            lines.append(
                f"{key}: the recomputed decision (status) differs in {rep[key]['status_mismatch']} cycles"
            )
    return "\n".join(lines)


def within_tolerance(rep, tol_tau, tol_zr) -> bool:
    vals = ((rep["max_abs_tau_diff"], tol_tau), (rep["max_abs_zeta_r_diff"], tol_zr))
    return (
        all(v is not None and v <= t for v, t in vals)
        and not rep["tau"]["nonfinite_cycles"]
        and not rep["zeta_r"]["nonfinite_cycles"]
        and not rep["tau"].get("status_mismatch")
        and not rep["zeta_r"].get("status_mismatch")
    )


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="regress",
        description="Re-run the controller core (uvms_cbf_control ControllerCore) offline over the inputs "
        "recorded in a bag (odom, joint_states, wrench, zeta_r) and report the largest difference "
        "between recomputed and recorded zeta_r and tau.",
        epilog="examples:\n  regress bags/20250101-120000_paper\n"
        "  regress bags/run --max-cycles 500 --tol-tau 1e-6 --json /tmp/regress.json\n"
        "exit codes: 0 within tolerance, 3 differences above tolerance, 1 unreadable bag or core not "
        "buildable, 2 bad usage or an invalid scenario (one line FILE:LINE: ...)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory recorded from the node graph")
    p.add_argument(
        "--scenario", metavar="YAML", default=None, help="scenario file (default: BAG/scenario.yaml)"
    )
    p.add_argument(
        "--max-cycles", type=int, default=None, metavar="N", help="only the first N cycles of each layer"
    )
    p.add_argument(
        "--tol-tau", type=float, default=1e-6, metavar="X", help="tolerance on |tau diff| (default 1e-6)"
    )
    p.add_argument(
        "--tol-zeta-r",
        type=float,
        default=1e-9,
        metavar="X",
        help="tolerance on |zeta_r diff| (default 1e-9)",
    )
    p.add_argument("--json", metavar="PATH", default=None, help="also write the result as JSON")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.max_cycles is not None and args.max_cycles < 1:
            raise UsageError("--max-cycles must be >= 1")
    except UsageError as exc:
        return usage_error("regress", exc)
    try:
        with open_bag(args.bag, required=REQUIRED_TOPICS) as bag:
            rep = run_regression(bag, args.scenario, args.max_cycles)
    except BagError as exc:
        print(f"regress: error: {exc}", file=sys.stderr)
        return 1
    except ScenarioError as exc:
        print(f"regress: error: invalid scenario: {exc}", file=sys.stderr)
        return 2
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
