"""The physical limit of current rejection (derivation note D23): the largest current the true plant's
thrusters and arm joints can reject while the vehicle holds station at the contact posture.

No controller is involved. The vehicle-manipulator is held at q0 (the scenario's contact posture) at zero
velocity and zero acceleration while the tool presses on the wall with the desired normal force f_d;
paper eq. (7), M zeta_dot + c + d + g + J^T lambda = tau, then asks for the generalized force

    tau_req(t) = c(q0, 0, v_c(t), a_c(t)) + d(q0, 0, v_c(t)) + g(q0) + J(q0)^T lambda_I,
    lambda_I = [f_d n_s_I; 0]      (the wrench BY the tool ON the wall, docs/core-api.md),

where, at zeta = 0, c is the added-mass Coriolis (Munk) term C_A(nu_r) nu_r of the relative velocity
nu_r = -[R_IB^T v_c; 0] minus the current-inertia force tau_c (the water's acceleration acting through the
added mass, UVMSModel.current_inertia_force), d the drag of the vehicle and of the links, g the weight and
buoyancy. Every term comes from UVMSModel.terms, the model the plant integrates, so the numbers are the
plant's. tau_req is achievable at time t iff

    exists f in R^8:  B f = tau_req[:6],  f_min <= f <= f_max   and   |tau_req[6:]| <= joint_effort_max,

decided by the linear program  max s  s.t.  B f = tau_req[:6],  f_min + s <= f <= f_max - s: its optimum
s* (N) is the thrust headroom every thruster keeps at the best allocation (s* < 0: the box would have to
be widened by |s*| N on every thruster). A current v_c(t) = A sin(omega t) u (omega = 0: the steady
v_c = A u) is rejectable iff tau_req(t) is achievable at every t of a period; limit() finds the largest
such amplitude A by bisection. u is used as given, not normalised: u = (1, 1, 1) makes A the amplitude per
{I} axis, as the paper's current.

Pure functions of numpy arrays and the model objects (no ROS); scipy's HiGHS solves the LPs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog, minimize_scalar

from uvms_model.thrusters import ThrusterAllocation

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw", "joint_1", "joint_2", "joint_3", "joint_4")
PHASES = 64  # phases sampled over one period of a sinusoidal current (the worst one is then refined)
TOL = 1e-3  # bisection tolerance on the amplitude, m/s
A_MAX = 20.0  # largest amplitude searched, m/s (a limit at A_MAX means: not found below it)
DUAL_TOL = 1e-7  # a thrust bound whose LP dual exceeds this binds (the duals sum to 1)
_LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def contact_wrench(n_s_I, f_d: float) -> np.ndarray:
    """lambda_I (6,): the normal force f_d (N) exerted BY the tool ON the wall along the plane's inward
    normal n_s_I, no torque about the tool tip (the frictionless contact of ContactModel.wrench_I)."""
    n = np.asarray(n_s_I, dtype=float).reshape(3)
    return np.concatenate([float(f_d) * n / np.linalg.norm(n), np.zeros(3)])


def wrench_parts(model, q0, lambda_I, v_c_I, a_c_I) -> dict:
    """The terms of tau_req (each (10,)) at zeta = 0: 'drag' d, 'munk' C_A(nu_r) nu_r (c without the
    current inertia; C_RB(0) 0 = 0), 'inertia' -tau_c (the current's acceleration through the added mass),
    'restoring' g(q0), 'contact' J(q0)^T lambda_I. Their sum is station_keeping_wrench()."""
    q0 = np.asarray(q0, dtype=float)
    zeta = np.zeros(10)
    v = np.asarray(v_c_I, dtype=float).reshape(3)
    a = np.asarray(a_c_I, dtype=float).reshape(3)
    terms = model.terms(q0, zeta, v)
    return {
        "drag": terms.d,
        "munk": terms.c,
        "inertia": -model.current_inertia_force(q0, zeta, v, a),
        "restoring": terms.g,
        "contact": terms.J.T @ np.asarray(lambda_I, dtype=float),
    }


def station_keeping_wrench(model, q0, lambda_I, v_c_I, a_c_I) -> np.ndarray:
    """tau_req (10,) that holds the system at q0 with zeta = 0 and zeta_dot = 0 (paper eq. (7)):
    c + d + g + J^T lambda_I from UVMSModel.terms with the current v_c_I (3,) m/s and its acceleration
    a_c_I (3,) m/s^2 in {I} (the plant's own terms: c includes C_A(nu_r) nu_r and -tau_c)."""
    q0 = np.asarray(q0, dtype=float)
    t = model.terms(q0, np.zeros(10), np.asarray(v_c_I, float), np.asarray(a_c_I, float))
    return t.c + t.d + t.g + t.J.T @ np.asarray(lambda_I, dtype=float)


@dataclass(frozen=True)
class Feasibility:
    """Whether one tau_req is achievable, and by how much (feasible())."""

    ok: bool  # thrust_margin >= 0 and joint_margin >= 0
    margin: float  # min(thrust_margin, joint_margin): its sign decides (mixed units: N and N m)
    thrust_margin: float  # s* of the LP, N: headroom of every thruster at the best allocation
    joint_margin: float  # joint_effort_max - max |tau_req[6:]|, N m
    thrust: np.ndarray  # (8,) the LP's allocation f (B f = tau_req[:6] exactly, to rounding)
    at_max: tuple  # indices of the thrusters whose upper bound binds (nonzero LP dual), at f_max - s*
    at_min: tuple  # indices of the thrusters whose lower bound binds, at f_min + s*
    limiting_direction: np.ndarray  # (6,) unit -ds*/dtau_B: the wrench direction that costs most headroom
    joint_worst: int  # index (0..3) of the joint with the largest |tau_req[6 + j]|


def thrust_margin(wrench_B, allocation: ThrusterAllocation):
    """(s*, f, y, mu_max, mu_min): max s s.t. B f = wrench_B, f_min + s <= f <= f_max - s (HiGHS); the
    allocation f (8,) (projected onto B f = wrench_B); y = -ds*/dwrench_B (6,) (the equality duals);
    mu_max, mu_min (8,) >= 0 the duals of the upper / lower thrust bounds (nonzero: that bound binds;
    they sum to 1, the objective's weight on s)."""
    B = allocation.B
    lo, hi = allocation.f_min, allocation.f_max
    w = np.asarray(wrench_B, dtype=float).reshape(6)
    n = B.shape[1]
    # x = [f (n); s]; minimise -s
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    eye = np.eye(n)
    ones = np.ones((n, 1))
    A_ub = np.block([[eye, ones], [-eye, ones]])  # f + s <= hi ; -f + s <= -lo
    b_ub = np.concatenate([hi, -lo])
    A_eq = np.hstack([B, np.zeros((B.shape[0], 1))])
    res = linprog(
        cost,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=w,
        bounds=[(None, None)] * (n + 1),
        method="highs",
        options=_LP_OPTIONS,
    )
    if res.status != 0:  # cannot happen for a full-rank B (the LP is feasible and bounded), but say so
        raise RuntimeError(f"thrust-margin LP failed: {res.message}")
    f = res.x[:n]
    f = f + np.linalg.lstsq(B, w - B @ f, rcond=None)[0]  # remove the solver's equality residual
    s = float(min(np.min(hi - f), np.min(f - lo)))
    y = np.asarray(res.eqlin.marginals, dtype=float)  # d(-s*)/dw
    mu = np.abs(np.asarray(res.ineqlin.marginals, dtype=float))  # > 0: the bound binds (dual weight)
    return s, f, y, mu[:n], mu[n:]


def feasible(tau_req, allocation: ThrusterAllocation, joint_effort_max: float) -> Feasibility:
    """Is tau_req (10,) achievable by thrusts within [f_min, f_max] (B f = tau_req[:6]) and joint efforts
    within +-joint_effort_max (N m)? Returns the Feasibility with both margins."""
    tau = np.asarray(tau_req, dtype=float).reshape(10)
    s, f, y, mu_max, mu_min = thrust_margin(tau[:6], allocation)
    joint = np.abs(tau[6:])
    jm = float(joint_effort_max - joint.max())
    at_max = tuple(int(i) for i in np.flatnonzero(mu_max > DUAL_TOL))
    at_min = tuple(int(i) for i in np.flatnonzero(mu_min > DUAL_TOL))
    ny = float(np.linalg.norm(y))
    return Feasibility(
        ok=bool(s >= 0.0 and jm >= 0.0),
        margin=float(min(s, jm)),
        thrust_margin=s,
        joint_margin=jm,
        thrust=f,
        at_max=at_max,
        at_min=at_min,
        limiting_direction=y / ny if ny > 0.0 else y,
        joint_worst=int(np.argmax(joint)),
    )


@dataclass(frozen=True)
class Problem:
    """What the limit is computed on: the true model, the contact posture, the contact wrench, the
    thrusters and the joint effort limit (problem_of(assembly) takes them from a scenario's assembly)."""

    model: object  # UVMSModel (the true plant's)
    q0: np.ndarray  # (11,)
    lambda_I: np.ndarray  # (6,)
    allocation: ThrusterAllocation
    joint_effort_max: float


def problem_of(assembly, f_d: float | None = None) -> Problem:
    """The Problem of an Assembly: model_true, q0, lambda_I = f_d n_s_I (f_d None: the largest f_d of
    the scenario's profile over its duration), the true plant's thrusters, dynamic.joint_effort_max."""
    sc = assembly.scenario
    if f_d is None:
        (_, _), (_, f_d) = sc.force.f_d.extrema(0.0, sc.duration)
    return Problem(
        model=assembly.model_true,
        q0=np.array(assembly.q0, dtype=float),
        lambda_I=contact_wrench(assembly.plane.n_s_I, f_d),
        allocation=ThrusterAllocation(assembly.params_true),
        joint_effort_max=float(sc.dynamic.joint_effort_max),
    )


def current_at(direction, amplitude: float, omega: float, phase: float):
    """(v_c_I, a_c_I) of v_c(t) = A sin(omega t) u at omega t = phase; omega = 0: the steady A u."""
    u = np.asarray(direction, dtype=float).reshape(3)
    if omega == 0.0:
        return amplitude * u, np.zeros(3)
    return amplitude * math.sin(phase) * u, amplitude * omega * math.cos(phase) * u


def evaluate(problem: Problem, direction, amplitude: float, omega: float, phase: float) -> Feasibility:
    """Feasibility of the station-keeping wrench of one current sample (current_at)."""
    v, a = current_at(direction, amplitude, omega, phase)
    tau = station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, v, a)
    return feasible(tau, problem.allocation, problem.joint_effort_max)


def phase_grid(omega: float, phases: int = PHASES) -> np.ndarray:
    """Phases omega t sampled over one period: k 2 pi / phases and the velocity peaks pi/2, 3 pi/2
    (where the acceleration is 0); the single phase 0 for a steady current."""
    if omega == 0.0:
        return np.zeros(1)
    grid = np.concatenate([2.0 * np.pi * np.arange(phases) / phases, [0.5 * np.pi, 1.5 * np.pi]])
    return np.unique(grid)


def worst_phase(problem: Problem, direction, amplitude: float, omega: float, phases: int = PHASES):
    """(phase, Feasibility) with the smallest margin over one period: the sampled minimum, then refined
    by a bounded scalar search between its two neighbours (the margin is continuous in the phase)."""
    grid = phase_grid(omega, phases)
    results = [evaluate(problem, direction, amplitude, omega, p) for p in grid]
    k = int(np.argmin([r.margin for r in results]))
    best_phase, best = float(grid[k]), results[k]
    if omega != 0.0 and len(grid) > 2:
        step = 2.0 * np.pi / phases
        lo, hi = grid[k] - step, grid[k] + step
        opt = minimize_scalar(
            lambda p: evaluate(problem, direction, amplitude, omega, p).margin,
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-4},
        )
        cand = evaluate(problem, direction, amplitude, omega, float(opt.x))
        if cand.margin < best.margin:
            best_phase, best = float(opt.x) % (2.0 * np.pi), cand
    return best_phase, best


@dataclass(frozen=True)
class Limit:
    """The largest rejectable amplitude of one current shape, and what binds there."""

    direction: np.ndarray  # (3,) u as given
    omega: float  # rad/s (0 = steady)
    amplitude: float  # m/s: the largest A found feasible at every phase
    amplitude_infeasible: float  # m/s: the smallest A found infeasible (< amplitude + tol); a_max if none
    tol: float
    bounded: bool  # False: still feasible at a_max (amplitude = a_max)
    phase: float  # omega t (rad) of the worst phase at amplitude_infeasible (0 for a steady current)
    at_limit: Feasibility  # at (amplitude_infeasible, phase): just beyond the limit
    binding: str  # 'thrusters' or 'joint_<k>': the smaller of the two margins there
    tau_req: np.ndarray  # (10,) at (amplitude_infeasible, phase)
    shares: np.ndarray  # (6,) load_shares(at_limit, tau_req[:6]): which DOFs load the binding face
    parts: dict = field(default_factory=dict)  # wrench_parts() there


def load_shares(feas: Feasibility, wrench_B) -> np.ndarray:
    """(6,) y_i w_i / sum_j y_j w_j with y = feas.limiting_direction: each DOF's part of the load on the
    binding face of the thrust polytope (y^T w is what the face limits; the shares sum to 1, a negative
    share is a DOF whose demand relieves that face). Moments and forces become comparable this way."""
    w = np.asarray(wrench_B, dtype=float).reshape(6)
    load = feas.limiting_direction * w
    total = float(load.sum())
    return load / total if total != 0.0 else np.zeros(6)


def limit(
    problem: Problem,
    direction,
    omega: float = 0.0,
    *,
    phases: int = PHASES,
    tol: float = TOL,
    a_max: float = A_MAX,
) -> Limit:
    """The largest A (m/s, to tol) such that v_c(t) = A sin(omega t) u (omega = 0: A u, steady) is
    rejectable at every phase (worst_phase). Bracketed by doubling from 0.25 m/s, then bisected.
    A = 0 infeasible (e.g. the restoring and contact terms alone exceed the actuators) gives amplitude 0."""
    if not (math.isfinite(omega) and omega >= 0.0):
        raise ValueError(f"omega must be a finite number >= 0 rad/s, got {omega}")
    u = np.asarray(direction, dtype=float).reshape(3)
    if not np.all(np.isfinite(u)) or not np.any(u != 0.0):
        raise ValueError(f"direction must be a finite nonzero 3-vector, got {u.tolist()}")
    if not (tol > 0.0 and a_max > tol):
        raise ValueError(f"need 0 < tol < a_max, got tol={tol}, a_max={a_max}")

    def ok(a):
        return worst_phase(problem, u, a, omega, phases)

    lo, hi = 0.0, None
    ph0, r0 = ok(0.0)
    if not r0.ok:
        hi, bad = 0.0, (ph0, r0)
    else:
        a = min(0.25, a_max)
        while True:
            ph, r = ok(a)
            if not r.ok:
                hi, bad = a, (ph, r)
                break
            lo = a
            if a >= a_max:
                break
            a = min(2.0 * a, a_max)
    if hi is None:  # feasible up to a_max
        ph, r = bad = ok(a_max)
        amp, bounded, a_bad = a_max, False, a_max
    else:
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            ph, r = ok(mid)
            if r.ok:
                lo = mid
            else:
                hi, bad = mid, (ph, r)
        amp, bounded, a_bad = lo, True, hi
    ph, r = bad
    v, acc = current_at(u, a_bad, omega, ph)
    tau = station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, v, acc)
    binding = "thrusters" if r.thrust_margin <= r.joint_margin else f"joint_{r.joint_worst + 1}"
    return Limit(
        direction=u.copy(),
        omega=float(omega),
        amplitude=float(amp),
        amplitude_infeasible=float(a_bad),
        tol=float(tol),
        bounded=bounded,
        phase=float(ph),
        at_limit=r,
        binding=binding,
        tau_req=tau,
        shares=load_shares(r, tau[:6]),
        parts=wrench_parts(problem.model, problem.q0, problem.lambda_I, v, acc),
    )


STEADY_DIRECTIONS = (
    ("+x", (1.0, 0.0, 0.0)),
    ("-x", (-1.0, 0.0, 0.0)),
    ("+y", (0.0, 1.0, 0.0)),
    ("-y", (0.0, -1.0, 0.0)),
    ("+z", (0.0, 0.0, 1.0)),
    ("-z", (0.0, 0.0, -1.0)),
    ("+(1,1,1)", (1.0, 1.0, 1.0)),
    ("-(1,1,1)", (-1.0, -1.0, -1.0)),
)
DIAGONAL = (1.0, 1.0, 1.0)  # the paper's current: the same sinusoid on x, y and z of {I}
OMEGAS = (0.1, 0.25, 0.5, 0.6)  # rad/s


def standard_cases(omegas=OMEGAS) -> list:
    """[(label, direction, omega)]: steady currents along +-x, +-y, +-z of {I} and +-(1, 1, 1), then the
    sinusoid A sin(omega t) (1, 1, 1) for each omega (rad/s, > 0) (the table of derivation note D23)."""
    cases = [(f"steady {lab}", d, 0.0) for lab, d in STEADY_DIRECTIONS]
    cases += [(f"A sin(wt) (1,1,1), w = {w:.4g}", DIAGONAL, float(w)) for w in omegas]
    return cases


def limit_amplitude(assembly, direction, omega: float = 0.0, **kwargs) -> float:
    """limit(problem_of(assembly), direction, omega, **kwargs).amplitude, m/s (per unit of direction)."""
    return limit(problem_of(assembly), direction, omega, **kwargs).amplitude


def surge_closed_form(problem: Problem, sign: float = 1.0) -> float:
    """An independent estimate of the steady surge limit (m/s): the current speed v at which the vehicle's
    own surge drag X_u v + X_uu v^2 (the true model's D_lin[0], D_quad[0]) equals the surge thrust the
    horizontal thrusters can give in the needed sense (max of -sign (B f)_x over the box, every other
    wrench component free), corrected by the contact's reaction (J^T lambda)_surge. Ignores the link drag,
    the restoring terms and the coupling to the other DOFs (pitch from the thrusters' offset, roll, yaw)."""
    B = problem.allocation.B
    lo, hi = problem.allocation.f_min, problem.allocation.f_max
    row = -sign * B[0]  # a current +x (sign +1) needs thrust along -x
    cap = float(np.sum(np.where(row > 0.0, row * hi, row * lo)))
    push = float((problem.model.jacobian(problem.q0).T @ problem.lambda_I)[0])  # the wall's reaction in surge
    need = cap + sign * push  # sign +1: the wall's reaction helps (tau_x = d_x + push, d_x < 0)
    X_u, X_uu = float(problem.model.D_lin[0]), float(problem.model.D_quad[0])
    return (-X_u + math.sqrt(X_u * X_u + 4.0 * X_uu * need)) / (2.0 * X_uu)
