"""THE safety verdict (uvms_analysis.verdict.judge) on metrics with known values: every condition fails
alone, an unknown value fails its condition, the reasons and the violated conditions agree, and the kinds
split the task's bounds from the controller's own conditions."""

import pytest

from uvms_analysis.metrics import SLACK_TOL
from uvms_analysis.verdict import BOUNDS, TIMING_TOLERANCE, Condition, Kind, judge

OK = {
    "contact_lost": False,
    "contact_lost_samples": 0,
    "force_min_N": 0.5,
    "force_max_N": 1.5,
    "f_min_N": 0.2,
    "f_max_N": 1.8,
    "max_error_ratio": 0.5,
    "max_error_ratio_per_coord": dict.fromkeys(("f", "y", "z", "o1", "o2", "o3"), 0.5),
    "max_xi": 0.5,
    "min_barrier": 0.01,
    "slack_max": 0.0,
    "qp_infeasible": 0,
    "qp_solves": 1000,
    "delayed_cycles": 0,
    "late_applications": None,  # a synchronous run: nothing applied late by construction
}


def with_ratio(coord, value):
    per = dict(OK["max_error_ratio_per_coord"], **{coord: value})
    known = [v for v in per.values() if v is not None]
    return dict(
        OK, max_error_ratio_per_coord=per, max_error_ratio=max(known) if None not in per.values() else None
    )


def test_a_run_inside_everything_is_safe():
    v = judge(OK)
    assert v.safe and v.violated == frozenset() and v.reasons == ()


@pytest.mark.parametrize(
    "change,condition,reason",
    [
        (
            dict(contact_lost=True, contact_lost_samples=3),
            Condition.CONTACT,
            "in_contact false in 3 sample(s)",
        ),
        (dict(force_min_N=0.1), Condition.F_MIN, "force_min_N 0.1 < f_min 0.2"),
        (dict(force_max_N=1.9), Condition.F_MAX, "force_max_N 1.9 > f_max 1.8"),
        (dict(max_xi=1.0), Condition.XI, "max_xi 1 >= 1"),
        (dict(min_barrier=-1e-6), Condition.BARRIER, "min_barrier -1e-06 < 0"),
        (dict(slack_max=2 * SLACK_TOL), Condition.SLACK, "(CBF row relaxed)"),
        (dict(qp_infeasible=2), Condition.QP, "qp_infeasible = 2 cycles"),
    ],
)
def test_each_condition_fails_alone(change, condition, reason):
    v = judge(dict(OK, **change))
    assert not v.safe and v.violated == {condition}
    assert len(v.reasons) == 1 and reason in v.reasons[0], v.reasons


@pytest.mark.parametrize(
    "coord,condition", [("f", Condition.E_F), ("y", Condition.E_Y), ("o3", Condition.E_O3)]
)
def test_an_error_at_its_bound_fails_that_coordinate(coord, condition):
    v = judge(with_ratio(coord, 1.0))  # ratio exactly 1: on the bound, not inside
    assert not v.safe and v.violated == {condition}
    assert v.reasons == ("max_error_ratio 1 >= 1 (error left its bound)",)


@pytest.mark.parametrize(
    "key", ["contact_lost", "force_min_N", "max_xi", "min_barrier", "slack_max", "qp_infeasible"]
)
def test_an_unknown_value_fails_its_condition(key):
    v = judge(dict(OK, **{key: None}))
    assert not v.safe and v.reasons == (f"{key} unknown",) and len(v.violated) == 1


def test_unknown_force_limits_fail_both_and_an_unknown_ratio_its_coordinate():
    v = judge(dict(OK, f_min_N=None))
    assert (
        v.violated == {Condition.F_MIN, Condition.F_MAX}
        and "force limits f_min/f_max unknown" in v.reasons[0]
    )
    v = judge(with_ratio("z", None))  # an unknown ratio makes the maximum unknown too (compute_metrics)
    assert v.violated == {Condition.E_Z} and v.reasons == ("max_error_ratio unknown",)
    v = judge(dict(OK, max_error_ratio_per_coord=dict(OK["max_error_ratio_per_coord"], z=None)))
    assert v.violated == {Condition.E_Z} and "max_error_ratio_per_coord unknown for e_z" in v.reasons[0]


def test_reasons_and_violated_conditions_agree_and_the_kinds_split_bounds_from_the_controller():
    everything = dict(
        with_ratio("y", 1.2), contact_lost=True, force_max_N=2.0, max_xi=1.1, min_barrier=-1.0, slack_max=1.0
    )
    everything["qp_infeasible"] = 1
    v = judge(everything)
    assert not v.safe and len(v.reasons) == 7
    assert v.violated == {
        Condition.CONTACT,
        Condition.F_MAX,
        Condition.E_Y,
        Condition.XI,
        Condition.BARRIER,
        Condition.SLACK,
        Condition.QP,
    }
    assert v.bounds_violated == {Condition.CONTACT, Condition.F_MAX, Condition.E_Y, Condition.XI}
    assert {c for c in Condition if c.kind is Kind.CONTROLLER} == {
        Condition.BARRIER,
        Condition.SLACK,
        Condition.QP,
    }
    assert set(BOUNDS) == set(Condition) - {
        Condition.BARRIER,
        Condition.SLACK,
        Condition.QP,
        Condition.DEADLINES,
    }
    assert v.label == "UNSAFE" and not v.timing_failed


@pytest.mark.parametrize(
    "change,failed",
    [
        (dict(delayed_cycles=10), False),  # 1 % of 1000: within TIMING_TOLERANCE
        (dict(delayed_cycles=11), True),
        (dict(delayed_cycles=0, late_applications=50, late_unflagged=0), False),  # flagged: the certificate's
        (dict(delayed_cycles=0, late_applications=50, late_unflagged=1), True),  # one unflagged late start
    ],
)
def test_a_graph_that_misses_its_deadlines_is_a_timing_failure_not_unsafe(change, failed):
    assert TIMING_TOLERANCE == 0.01
    v = judge(dict(OK, **change))
    assert v.timing_failed is failed and v.bounds_kept
    assert v.label == ("TIMING FAILURE" if failed else "SAFE")
    assert v.violated == ({Condition.DEADLINES} if failed else frozenset())
    assert Condition.DEADLINES.kind is Kind.TIMING


def test_a_timing_failure_with_a_bound_left_is_both_and_an_unknown_delay_count_fails():
    v = judge(dict(OK, delayed_cycles=500, contact_lost=True, contact_lost_samples=1))
    assert v.label == "UNSAFE, TIMING FAILURE" and v.violated == {Condition.CONTACT, Condition.DEADLINES}
    v = judge({k: val for k, val in OK.items() if k != "delayed_cycles"})
    assert v.violated == {Condition.DEADLINES} and v.reasons == ("delayed_cycles unknown",)
