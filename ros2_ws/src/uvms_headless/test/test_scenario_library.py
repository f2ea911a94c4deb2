"""The v2 scenario library runs headless (the same core as the nodes), shortened where stated, and
each scenario really exercises what it is named for. Bounds are judged by THE verdict's bound conditions
(uvms_analysis.verdict: contact, force limits, errors against the time-varying f_d, xi) and on the TRUE
errors and barriers at every controller tick, with no tolerance added."""

import sys
from pathlib import Path

import numpy as np
import pytest

from uvms_analysis.verdict import Condition
from uvms_headless.loop import run_headless
from uvms_scenario.assembly import assemble, current_model
from uvms_scenario.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_closed_loop import true_plant_violations, verdict_of  # noqa: E402  (one definition of both here)


@pytest.fixture(scope="module")
def runs():
    spec = {"breathing_force": 30.0, "stiff_wall": 30.0, "wall_patch": 45.0, "steady_current": 20.0}
    out = {}
    for name, duration in spec.items():
        sc = load_scenario(name)
        out[name] = (sc, run_headless(sc, duration=duration))
    return out


def test_breathing_force_tracks_a_moving_reference_inside_every_bound(runs):
    sc, ts = runs["breathing_force"]
    f_d = sc.force.f_d.values(ts.t)[0]
    assert np.ptp(f_d) > 0.3  # the reference breathes (0.2 N amplitude)
    assert np.allclose(ts.e_true[:, 0], ts.f_true - f_d, atol=1e-12)  # e_f judged against f_d(t)
    assert verdict_of(ts, sc).bounds_violated == frozenset(), verdict_of(ts, sc)
    assert true_plant_violations(ts) == {}, true_plant_violations(ts)
    assert np.all(ts.qp_ok) and np.nanmax(ts.slack) < 1e-9
    # the true force follows f_d(t): after the start-up transient the error is small against the swing
    late = ts.t > 10.0
    assert np.max(np.abs(ts.e_true[late, 0])) < 0.5 * 0.2


def test_stiff_wall_twice_as_stiff_as_assumed_stays_inside_every_bound(runs):
    sc, ts = runs["stiff_wall"]
    assert sc.contact.k == 2 * sc.contact.k_hat and not sc.k_outside_range
    assert verdict_of(ts, sc).bounds_violated == frozenset(), verdict_of(ts, sc)
    assert true_plant_violations(ts) == {}, true_plant_violations(ts)
    assert np.all(ts.qp_ok)


def test_wall_patch_changes_the_true_stiffness_during_the_run(runs):
    sc, ts = runs["wall_patch"]
    asm = assemble(sc)
    assert [asm.contact.stiffness(t) for t in (10.0, 30.0, 44.0)] == [300.0, 420.0, 200.0]
    # the harder patch raises the force at once (same deformation, 1.4 x stiffer), the softer lowers it
    t_phys = ts.t_phys
    i20 = int(np.searchsorted(t_phys, 20.0))
    i40 = int(np.searchsorted(t_phys, 40.0))
    assert ts.f_phys[i20 + 1] / ts.f_phys[i20 - 1] == pytest.approx(1.4, rel=0.02)
    assert ts.f_phys[i40 + 1] / ts.f_phys[i40 - 1] == pytest.approx(200.0 / 420.0, rel=0.02)
    # the controller keeps contact and the force range; it needs slack on the patch (reported, not hidden)
    v = verdict_of(ts, sc).violated
    assert not v & {Condition.CONTACT, Condition.F_MIN, Condition.F_MAX}, v


def test_steady_current_has_bias_and_gusts(runs):
    sc, ts = runs["steady_current"]
    cur = current_model(sc)
    v = np.array([cur(t) for t in np.arange(0.0, 200.0, 0.1)])
    assert np.allclose(v.mean(axis=0), [0.1, 0.05, 0.0], atol=0.02)  # bias, seed 11 (fixed: no flake)
    assert np.all(v.std(axis=0) > 0.5 * np.array([0.02, 0.02, 0.01]))  # gusts present
    assert verdict_of(ts, sc).bounds_violated == frozenset(), verdict_of(ts, sc)
    assert true_plant_violations(ts) == {}, true_plant_violations(ts)
