"""Figures of recorded runs (matplotlib, Agg backend; no display needed).

Time axes are sim time (header stamps) in seconds from the first stamp of the run.
Paper figures: Fig. 2 force vs the desired f_d(t) with the time-varying bounds f_d(t) - Mlo_f and
f_d(t) + Mhi_f and the limits f_min, f_max; Fig. 3 first-level errors e with their (constant) bounds;
Fig. 4 second-level velocity errors zeta - zeta_r (= rho * xi) with +-rho.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uvms_ros_common import topics  # noqa: E402

from .bounds import effective_bounds, error_ratio  # noqa: E402
from .run_arrays import RunArrays  # noqa: E402
from .run_params import RunParams  # noqa: E402

# the six figures of one run (write_run_figures), in this order
FIGURES = (
    "fig2_force.png",
    "fig3_errors.png",
    "fig4_velocity_errors.png",
    "barriers.png",
    "qp_solve_time_hist.png",
    "tau_period_hist.png",
)

ERROR_LABELS = (("e_f", "N"), ("e_y", "m"), ("e_z", "m"), ("e_o1", "-"), ("e_o2", "-"), ("e_o3", "-"))
DOF_LABELS = (
    ("surge u", "m/s"),
    ("sway v", "m/s"),
    ("heave w", "m/s"),
    ("roll rate p", "rad/s"),
    ("pitch rate q", "rad/s"),
    ("yaw rate r", "rad/s"),
    ("joint 1", "rad/s"),
    ("joint 2", "rad/s"),
    ("joint 3", "rad/s"),
    ("joint 4", "rad/s"),
)


def rel_s(stamp_ns, t0) -> np.ndarray:
    return (np.asarray(stamp_ns, dtype=np.int64) - t0).astype(float) * 1e-9


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def desired_force_band(arrays: RunArrays, params: RunParams):
    """(f_d, t, Mlo_f, Mhi_f) at the status samples (t: s from the run's first stamp), f_d None if unknown.

    f_d(t): the scenario's profile at the samples' absolute sim-time stamps (= scenario time, see
    uvms_analysis.metrics), else the kinematic status's f_desired (what the controller used), else None.
    Mlo_f / Mhi_f: the status bounds of e_f, the scenario's where a status bound is not > 0."""
    src, _ = arrays.status_samples()
    t = rel_s(src.stamp_ns, arrays.t0_ns())
    ks = arrays.kinematic
    f_d = params.desired_force_at(src.stamp_ns)
    if f_d is None and ks is not None and len(ks.f_desired):
        f_d = ks.f_desired if src is ks else np.interp(t, rel_s(ks.stamp_ns, arrays.t0_ns()), ks.f_desired)
    lo, hi = effective_bounds(
        src.e_lower[:, :1],
        src.e_upper[:, :1],
        None if params.M_lo is None else float(params.M_lo[0]),
        None if params.M_hi is None else float(params.M_hi[0]),
    )
    return f_d, t, lo[:, 0], hi[:, 0]


def fig_force(ax, arrays, params, label_prefix="", color=None, bounds=True):
    t0 = arrays.t0_ns()
    c = arrays.contact
    ax.plot(
        rel_s(c.stamp_ns, t0),
        c.f,
        color=color,
        lw=1.2,
        zorder=3,  # above the noisy measured force
        label=f"{label_prefix}f true (contact_true)",
    )
    ks = arrays.kinematic
    if ks is not None and len(ks.f_measured):
        ax.plot(
            rel_s(ks.stamp_ns, t0),
            ks.f_measured,
            color=color,
            lw=0.6,
            alpha=0.45,
            label=f"{label_prefix}f measured (kinematic_status)",
        )
    if not bounds:
        return
    f_d, t, lo_f, hi_f = desired_force_band(arrays, params)
    if f_d is not None:
        ax.plot(t, f_d, "k--", lw=1.0, label="f_d(t)")
        ax.plot(t, f_d - lo_f, "r:", lw=1.0, label="f_d(t) - Mlo_f")
        ax.plot(t, f_d + hi_f, "r-.", lw=1.0, label="f_d(t) + Mhi_f")
    if params.f_min is not None:
        ax.axhline(params.f_min, color="m", lw=1.0, label=f"f_min = {params.f_min:g} N")
    if params.f_max is not None:
        ax.axhline(params.f_max, color="m", lw=1.0, ls="--", label=f"f_max = {params.f_max:g} N")


def plot_force(path, arrays, params, title):
    fig, ax = plt.subplots(figsize=(9, 4.5))
    fig_force(ax, arrays, params)
    ax.set_xlabel("time t (s, sim)")
    ax.set_ylabel("normal force f (N)")
    ax.set_title(f"Contact force f vs desired f_d(t) with bounds (Fig. 2) - {title}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    _save(fig, path)


def plot_errors(path, arrays, params, title):
    src, name = arrays.status_samples()
    t = rel_s(src.stamp_ns, arrays.t0_ns())
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for i, ax in enumerate(axes.ravel()):
        lab, unit = ERROR_LABELS[i]
        ax.plot(t, src.e[:, i], lw=1.0, label=lab)
        ax.plot(t, -src.e_lower[:, i], "r:", lw=1.0, label="-Mlo")
        ax.plot(t, src.e_upper[:, i], "r-.", lw=1.0, label="+Mhi")
        ax.axhline(0.0, color="k", lw=0.4)
        ax.set_ylabel(f"{lab} ({unit})")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s, sim)")
    fig.suptitle(f"First-level errors e with bounds (Fig. 3, {name}) - {title}")
    _save(fig, path)


def plot_velocity_errors(path, arrays, params, title):
    cs = arrays.controller
    t = rel_s(cs.stamp_ns, arrays.t0_ns())
    xi = cs.xi
    n = xi.shape[1] if xi.ndim == 2 else 0
    rho = params.rho
    scaled = rho is not None and len(rho) == n
    fig, axes = plt.subplots(max(1, (n + 1) // 2), 2, figsize=(11, 10), sharex=True, squeeze=False)
    for i, ax in enumerate(axes.ravel()):
        if i >= n:
            ax.set_visible(False)
            continue
        lab, unit = DOF_LABELS[i] if i < len(DOF_LABELS) else (f"dof {i}", "")
        if scaled:
            ax.plot(t, rho[i] * xi[:, i], lw=1.0, label="zeta - zeta_r = rho xi")
            ax.axhline(rho[i], color="r", ls="-.", lw=1.0, label=f"+rho = {rho[i]:g}")
            ax.axhline(-rho[i], color="r", ls=":", lw=1.0, label="-rho")
            ax.set_ylabel(f"{lab} ({unit})")
        else:
            ax.plot(t, xi[:, i], lw=1.0, label="xi (rho unknown)")
            ax.axhline(1.0, color="r", ls="-.", lw=1.0, label="+1")
            ax.axhline(-1.0, color="r", ls=":", lw=1.0, label="-1")
            ax.set_ylabel(f"xi {lab} (-)")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s, sim)")
    what = (
        "zeta - zeta_r with +-rho"
        if scaled
        else "xi = rho^-1 (zeta - zeta_r) with +-1 (no rho in scenario.yaml)"
    )
    fig.suptitle(f"Second-level velocity errors {what} (Fig. 4) - {title}")
    _save(fig, path)


def plot_barriers(path, arrays, params, title):
    cs = arrays.controller
    ks = arrays.kinematic
    t0 = arrays.t0_ns()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    if ks is not None and len(ks.b_scaled):
        t = rel_s(ks.stamp_ns, t0)
        for i, (lab, _) in enumerate(ERROR_LABELS):
            a1.plot(t, ks.b_scaled[:, i], lw=1.0, label=f"b_{lab[2:]} scaled")
        a1.set_ylabel("scaled b_i (-)")
        a1.set_title("scaled barriers b_i / ((Mlo_i + Mhi_i)/2)^2 (kinematic_status)")
    else:
        t = rel_s(cs.stamp_ns, t0)
        for i, (lab, _) in enumerate(ERROR_LABELS):
            a1.plot(t, cs.b[:, i], lw=1.0, label=f"b_{lab[2:]}")
        a1.set_ylabel("raw b_i (N^2, m^2, -)")
        a1.set_title("raw barriers b_i (controller_status)")
    a1.axhline(0.0, color="k", lw=0.6)
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=7, ncol=3)
    t = rel_s(cs.stamp_ns, t0)
    a2.plot(t, cs.b_k, lw=1.0, label="b_k (soft-min, -)")
    a2.plot(t, cs.b_d, lw=1.0, label="b_d (energy barrier, J)")
    a2.plot(t, cs.b_v, lw=1.0, label="b_v (velocity barrier, -)")
    a2.axhline(0.0, color="k", lw=0.6)
    a2.set_xlabel("time t (s, sim)")
    a2.set_ylabel("barrier value")
    a2.set_title("b_k, b_d, b_v (controller_status)")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=8)
    fig.suptitle(f"Barrier functions (>= 0 inside the safe set) - {title}")
    _save(fig, path)


def plot_qp_hist(path, arrays, report, title):
    us = arrays.controller.solve_time * 1e6
    us = us[np.isfinite(us)]
    fig, ax = plt.subplots(figsize=(8, 4))
    if us.size:
        ax.hist(us, bins=min(60, max(5, us.size // 5)), color="C0", alpha=0.8, label=f"{us.size} cycles")
        for q, ls in ((50, "--"), (99, ":")):
            ax.axvline(np.percentile(us, q), color="k", ls=ls, label=f"p{q} = {np.percentile(us, q):.1f} us")
    ax.set_xlabel("QP solve time (us, wall)")
    ax.set_ylabel("cycles")
    ax.set_title(f"QP solve time (controller_status.solve_time) - {title}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)


def plot_tau_period_hist(path, arrays, report, title):
    tau = arrays.tau
    fig, ax = plt.subplots(figsize=(8, 4))
    for stamps, lab, col in (
        (tau.stamp_ns, "header stamps (sim)", "C0"),
        (tau.log_ns, "bag log time (wall)", "C1"),
    ):
        if stamps is None:  # no log times: a headless run
            continue
        d = np.diff(np.asarray(stamps, dtype=np.int64)).astype(float) * 1e-6
        if d.size:
            ax.hist(d, bins=60, alpha=0.6, color=col, label=f"{lab}: max {d.max():.2f} ms")
    ax.set_xlabel("period between consecutive /uvms/tau (ms)")
    ax.set_ylabel("count")
    ax.set_yscale("log")
    ax.set_title(f"{topics.TAU} period - {title}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, path)


def write_run_figures(out_dir, arrays: RunArrays, params: RunParams, report: dict) -> list:
    """Write the six FIGURES of one run into out_dir; returns their paths."""
    out_dir = Path(out_dir)
    title = str(report["scenario"])
    jobs = (
        (plot_force, params),
        (plot_errors, params),
        (plot_velocity_errors, params),
        (plot_barriers, params),
        (plot_qp_hist, report),
        (plot_tau_period_hist, report),
    )
    paths = []
    for name, (fn, extra) in zip(FIGURES, jobs, strict=True):
        fn(out_dir / name, arrays, extra, title)
        paths.append(out_dir / name)
    return paths


def write_compare_figures(out_dir, runs) -> list:
    """Overlay plots of several runs. runs: list of (label, arrays, params). Returns paths."""
    out_dir = Path(out_dir)
    paths = []
    fig, ax = plt.subplots(figsize=(10, 5))
    for k, (label, arrays, params) in enumerate(runs):
        fig_force(ax, arrays, params, label_prefix=f"{label}: ", color=f"C{k}", bounds=(k == 0))
    p0 = runs[0][2]
    ax.set_xlabel("time t (s, sim)")
    ax.set_ylabel("normal force f (N)")
    ax.set_title(
        "Contact force, " + " vs ".join(r[0] for r in runs) + f" (bounds of {runs[0][0]})"
        if p0 is not None
        else "Contact force"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, out_dir / "compare_force.png")
    paths.append(out_dir / "compare_force.png")

    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for k, (label, arrays, params) in enumerate(runs):
        src, _ = arrays.status_samples()
        t = rel_s(src.stamp_ns, arrays.t0_ns())
        for i, ax in enumerate(axes.ravel()):
            ax.plot(t, src.e[:, i], color=f"C{k}", lw=1.0, label=f"{label}")
            if k == 0:
                ax.plot(t, -src.e_lower[:, i], "r:", lw=0.8, label=f"bounds ({label})")
                ax.plot(t, src.e_upper[:, i], "r:", lw=0.8)
    for i, ax in enumerate(axes.ravel()):
        lab, unit = ERROR_LABELS[i]
        ax.set_ylabel(f"{lab} ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s, sim)")
    fig.suptitle("First-level errors e: " + " vs ".join(r[0] for r in runs))
    _save(fig, out_dir / "compare_errors.png")
    paths.append(out_dir / "compare_errors.png")

    fig, ax = plt.subplots(figsize=(10, 4))
    for k, (label, arrays, params) in enumerate(runs):
        src, _ = arrays.status_samples()
        lo, hi = effective_bounds(src.e_lower, src.e_upper, params.M_lo, params.M_hi)
        r = np.max(error_ratio(src.e, lo, hi), axis=1)
        ax.plot(rel_s(src.stamp_ns, arrays.t0_ns()), r, color=f"C{k}", lw=1.0, label=label)
    ax.axhline(1.0, color="r", ls="--", lw=1.0, label="bound (ratio 1)")
    ax.set_xlabel("time t (s, sim)")
    ax.set_ylabel("max_i e_i / bound_i (-)")
    ax.set_title("Largest error-to-bound ratio per sample")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out_dir / "compare_error_ratio.png")
    paths.append(out_dir / "compare_error_ratio.png")
    return paths
