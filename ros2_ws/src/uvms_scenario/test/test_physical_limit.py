"""The physical limit of current rejection (uvms_scenario.physical_limit, derivation note D23): the
station-keeping wrench is the one that holds the true plant still, the LP's verdict agrees with a direct
check and with the thruster allocator, the bisected limit is a feasibility boundary, a faster sinusoid
never raises it, and the surge limit agrees with a closed-form drag balance."""

import math

import numpy as np
import pytest

from uvms_scenario import physical_limit as pl
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario

DIAG = (1.0, 1.0, 1.0)


@pytest.fixture(scope="module")
def problem():
    return pl.problem_of(assemble(load_scenario("paper")))


def _tau(problem, direction, amplitude, omega, phase):
    v, a = pl.current_at(direction, amplitude, omega, phase)
    return pl.station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, v, a)


def test_problem_is_the_paper_contact_posture_with_f_d_on_the_wall(problem):
    assert np.allclose(problem.lambda_I, [1.0, 0, 0, 0, 0, 0])  # f_d = 1 N along n_s = +x of {I}
    assert problem.joint_effort_max == 9.0
    assert np.allclose(problem.allocation.f_min, -39.9) and np.allclose(problem.allocation.f_max, 51.4)


def test_zero_current_is_feasible_with_positive_margins(problem):
    r = pl.feasible(_tau(problem, DIAG, 0.0, 0.0, 0.0), problem.allocation, problem.joint_effort_max)
    assert r.ok and r.margin > 0.0
    assert r.thrust_margin > 30.0  # the restoring mismatch and 1 N of contact cost little of 39.9 N
    assert 0.0 < r.joint_margin < problem.joint_effort_max


@pytest.mark.parametrize("omega, phase", [(0.0, 0.0), (0.5, 0.3), (0.5, 2.0)])
def test_station_keeping_wrench_holds_the_true_plant_still(problem, omega, phase):
    """tau_req in the plant's own forward dynamics (same lambda, v_c, a_c) gives zeta_dot = 0: the sign
    conventions of c, d, g and J^T lambda are the plant's."""
    v, a = pl.current_at(DIAG, 0.4, omega, phase)
    tau = pl.station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, v, a)
    zdot = problem.model.forward_dynamics(problem.q0, np.zeros(10), tau, problem.lambda_I, v, a)
    assert np.max(np.abs(zdot)) < 1e-9
    # and the wrench is not trivially small (drag of 0.4 sin(phase) m/s per axis, or its inertia)
    assert np.linalg.norm(tau[:3]) > 5.0


def test_parts_add_up_and_the_inertia_part_is_the_added_mass_times_the_current_acceleration(problem):
    v, a = pl.current_at(DIAG, 0.4, 0.5, 0.0)  # phase 0: v = 0, a = A omega u: inertia only
    parts = pl.wrench_parts(problem.model, problem.q0, problem.lambda_I, v, a)
    tau = pl.station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, v, a)
    assert np.allclose(sum(parts.values()), tau, atol=1e-12)
    assert np.allclose(parts["drag"], 0.0) and np.allclose(parts["munk"], 0.0)  # no relative velocity
    # vehicle level at q0 (R_IB = I): -tau_c[:3] = -M_A,lin a_c, plus the links' added mass (small)
    m_a = problem.model.M_A_diag[:3]
    assert np.allclose(parts["inertia"][:3], -m_a * a, rtol=0.1)
    assert np.all(np.abs(parts["inertia"][:3]) > 0.5 * m_a * np.abs(a))


def test_lp_allocation_satisfies_the_wrench_and_the_bounds_and_agrees_with_the_allocator(problem):
    """At a feasible point the LP's thrusts give B f = tau_B to 1e-9 within the box; the allocator's own
    box-constrained least squares (ThrusterAllocation.allocate, a different algorithm) also reaches the
    wrench. Just beyond the limit both say no."""
    lim = pl.limit(problem, (1.0, 0.0, 0.0), 0.0)
    alloc = problem.allocation
    tau = _tau(problem, (1.0, 0.0, 0.0), 0.9 * lim.amplitude, 0.0, 0.0)
    r = pl.feasible(tau, alloc, problem.joint_effort_max)
    assert r.ok
    assert np.max(np.abs(alloc.B @ r.thrust - tau[:6])) < 1e-9
    assert np.all(r.thrust >= alloc.f_min) and np.all(r.thrust <= alloc.f_max)
    assert np.min(np.minimum(r.thrust - alloc.f_min, alloc.f_max - r.thrust)) == pytest.approx(
        r.thrust_margin, abs=1e-9
    )
    _, achieved, saturated = alloc.allocate(tau[:6])
    assert not saturated and np.allclose(achieved, tau[:6], atol=1e-6)
    beyond = _tau(problem, (1.0, 0.0, 0.0), 1.02 * lim.amplitude, 0.0, 0.0)
    assert not pl.feasible(beyond, alloc, problem.joint_effort_max).ok
    assert alloc.allocate(beyond[:6])[2]  # saturated


@pytest.mark.parametrize("direction, omega", [((1.0, 0.0, 0.0), 0.0), (DIAG, 0.5)])
def test_the_limit_is_a_feasibility_boundary(problem, direction, omega):
    lim = pl.limit(problem, direction, omega)
    assert lim.bounded and 0.3 < lim.amplitude < 1.5
    assert lim.amplitude < lim.amplitude_infeasible <= lim.amplitude + lim.tol
    below = pl.worst_phase(problem, direction, 0.98 * lim.amplitude, omega)[1]
    above = pl.worst_phase(problem, direction, 1.02 * lim.amplitude, omega)[1]
    assert below.ok and not above.ok
    # below the limit every sampled amplitude is feasible (no hole that the bisection stepped over)
    for a in np.linspace(0.0, lim.amplitude, 9):
        assert pl.worst_phase(problem, direction, a, omega)[1].ok
    # the phase grid holds the velocity peaks
    if omega:
        grid = pl.phase_grid(omega)
        assert np.any(np.isclose(grid, 0.5 * np.pi)) and np.any(np.isclose(grid, 1.5 * np.pi))


def test_a_faster_sinusoid_never_gives_a_larger_limit(problem):
    """Why this holds (not assumed, derivation note D23): the LP margin is concave in the wrench and
    tau_req(phi, omega) = base(phi) + omega A cos(phi) K with base(pi - phi) = base(phi), so for
    omega < omega' the wrench at (phi, omega) is a convex combination of those at (phi, omega') and
    (pi - phi, omega'): its margin is at least the worse of theirs. The peaks (acceleration 0) bound every
    sinusoid by the steady limits of +u and -u; near omega -> 0 it equals the smaller of them."""
    omegas = (0.1, 0.5, 2.0, 8.0)
    limits = [pl.limit(problem, DIAG, w).amplitude for w in omegas]
    assert all(b <= a for a, b in zip(limits, limits[1:], strict=False)), limits
    steady = min(pl.limit(problem, DIAG, 0.0).amplitude, pl.limit(problem, (-1.0, -1.0, -1.0), 0.0).amplitude)
    assert limits[0] <= steady and steady - limits[0] <= 2e-3
    # the current inertia does matter, but only at a fast current (the loss grows ~ omega^2)
    assert limits[0] - limits[-1] > 5e-3


def test_steady_single_axis_limits_match_the_quoted_band_and_a_closed_form_surge_balance(problem):
    """Issue 12 quotes 0.67-0.82 m/s for a steady current along one axis. The six limits span
    0.671-0.823: the band at two decimals. Surge against an independent estimate: vehicle drag
    X_u v + X_uu v^2 = the horizontal thrusters' surge capacity (+- the wall's 1 N), which ignores the
    link drag and the coupling to the other DOFs, so it bounds the LP's limit from above, closely."""
    limits = {lab: pl.limit(problem, d, 0.0).amplitude for lab, d in pl.STEADY_DIRECTIONS if "(" not in lab}
    assert round(min(limits.values()), 2) == 0.67 and round(max(limits.values()), 2) == 0.82
    assert min(limits, key=limits.get) in ("+y", "-y")  # sway: the largest quadratic drag, Y_vv
    for lab, sign in (("+x", 1.0), ("-x", -1.0)):
        closed = pl.surge_closed_form(problem, sign)
        assert limits[lab] <= closed + 1e-3
        assert limits[lab] == pytest.approx(closed, rel=0.02)


def test_the_arm_never_binds_on_the_paper_scenario(problem):
    for d in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
        lim = pl.limit(problem, d, 0.0)
        assert lim.binding == "thrusters"
        assert lim.at_limit.thrust_margin < 0.0 < lim.at_limit.joint_margin


def test_binding_thrusters_and_load_shares_name_the_dof(problem):
    lim = pl.limit(problem, (0.0, 1.0, 0.0), 0.0)
    assert np.sum(lim.shares) == pytest.approx(1.0)
    assert int(np.argmax(lim.shares)) == 1 and lim.shares[1] > 0.9  # sway
    assert set(lim.at_limit.at_max + lim.at_limit.at_min) <= {0, 1, 2, 3}  # horizontal thrusters
    lim = pl.limit(problem, (0.0, 0.0, -1.0), 0.0)
    assert int(np.argmax(lim.shares)) == 2  # heave
    assert set(lim.at_limit.at_min) <= {4, 5, 6, 7} and lim.at_limit.at_min  # vertical, at f_min


def test_bad_inputs_are_rejected(problem):
    with pytest.raises(ValueError, match="omega"):
        pl.limit(problem, DIAG, -0.1)
    with pytest.raises(ValueError, match="omega"):
        pl.limit(problem, DIAG, math.nan)
    with pytest.raises(ValueError, match="direction"):
        pl.limit(problem, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="tol"):
        pl.limit(problem, DIAG, 0.0, tol=0.0)


def test_standard_cases_cover_the_table(problem):
    cases = pl.standard_cases((0.25, 0.5))
    assert [c[2] for c in cases].count(0.0) == 8
    assert [c[2] for c in cases if c[2] > 0.0] == [0.25, 0.5]
    assert all(tuple(c[1]) == DIAG for c in cases if c[2] > 0.0)


def test_diagonal_limit_is_the_horizontal_thrusters_shared_budget(problem):
    """For a current along +-(1,1,1) the horizontal thrusters must give surge and sway at once:
    F_x + F_y = sqrt(2) (f_2 - f_3) <= sqrt(2) (f_max - f_min) = 129.1 N (T2 and T3 bind). With the
    vehicle drag alone, (X_u v + X_uu v^2) + Y_vv v^2 = 129.1 N -+ the wall's 1 N: an upper bound on the
    LP's limit (which also carries the link drag), within 2 %."""
    B, lo, hi = problem.allocation.B, problem.allocation.f_min, problem.allocation.f_max
    assert np.allclose(B[0] + B[1], [0.0, math.sqrt(2.0), -math.sqrt(2.0), 0, 0, 0, 0, 0])
    cap = math.sqrt(2.0) * (hi[1] - lo[2])
    X_u, X_uu, Y_vv = problem.model.D_lin[0], problem.model.D_quad[0], problem.model.D_quad[1]
    for sign in (1.0, -1.0):
        need = cap + sign * 1.0  # +x: the wall's reaction (1 N along +x) helps against the current
        closed = (-X_u + math.sqrt(X_u**2 + 4.0 * (X_uu + Y_vv) * need)) / (2.0 * (X_uu + Y_vv))
        lim = pl.limit(problem, (sign, sign, sign), 0.0)
        assert lim.amplitude <= closed and lim.amplitude == pytest.approx(closed, rel=0.02)
        assert set(lim.at_limit.at_max + lim.at_limit.at_min) == {1, 2}
