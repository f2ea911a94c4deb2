"""Scenario language v2: every new condition with a file that violates exactly it, one line with
FILE:LINE for every error, and the old forms meaning what they meant."""

import copy
import math

import numpy as np
import pytest
import yaml

from uvms_scenario.assembly import assemble, current_model, disturbance_bound
from uvms_scenario.scenario import load_scenario, resolve_scenario_path, scenario_from_dict
from uvms_scenario.schema import ScenarioError, dphi_interval


def _raw():
    with open(resolve_scenario_path("paper")) as fh:
        return yaml.safe_load(fh)


def _write(tmp_path, raw, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return str(p)


def _error(tmp_path, raw, assemble_too=False):
    path = _write(tmp_path, raw)
    with pytest.raises(ScenarioError) as ei:
        sc = load_scenario(path)
        if assemble_too:
            assemble(sc)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def test_force_profile_below_f_min_is_named_with_its_time(tmp_path):
    r = _raw()
    r["force"]["f_d"] = {"type": "sine", "mean": 1.0, "amplitude": 0.2, "omega": 0.5, "phase": 0.0}
    msg = _error(tmp_path, r)  # min f_d - Mlo_f = 0.8 - 0.7 = 0.1 < f_min = 0.2 at t = 3 pi / 2 / 0.5
    assert "f_d - Mlo_f > f_min fails at t = 9.42" in msg and "0.1" in msg and "f_min = 0.2" in msg
    assert msg.startswith(f"{tmp_path / 's.yaml'}:")


def test_force_profile_above_f_max_is_named_with_its_time(tmp_path):
    r = _raw()
    r["bounds"]["M_lo"][0] = 0.6
    r["force"]["f_d"] = {"type": "ramp", "start": 1.0, "end": 1.4, "t0": 10.0, "t1": 20.0}
    msg = _error(tmp_path, r)  # f_d + Mhi_f = 1.4 + 0.5 = 1.9 > 1.8 from t = 20 s on
    assert "f_d + Mhi_f < f_max fails at t = 20" in msg and "1.9" in msg


def test_initial_force_error_uses_the_profile_at_zero(tmp_path):
    r = _raw()
    r["force"]["f_d"] = {"type": "ramp", "start": 1.2, "end": 1.0, "t0": 0.0, "t1": 10.0}
    msg = _error(tmp_path, r)  # e_f(0) = 0.45 - 1.2 = -0.75 < -0.7
    assert "e_f(0) = f0 - f_d(0) = -0.75" in msg


def test_dphi_bounds_derived_from_k_range():
    lo, hi = dphi_interval("quadratic", 240.0, 360.0, 0.2, 1.8)
    assert lo == pytest.approx(2 * math.sqrt(240 * 0.2)) and hi == pytest.approx(2 * math.sqrt(360 * 1.8))
    assert dphi_interval("linear", 100.0, 200.0, 0.2, 1.8) == (100.0, 200.0)
    assert dphi_interval("hertz", 100.0, 100.0, 1.0, 1.0)[0] == pytest.approx(1.5 * 100 ** (2 / 3))


def test_explicit_dphi_must_cover_the_derived_interval(tmp_path):
    r = _raw()
    r["contact"]["k_range"] = [240.0, 360.0]
    r["contact"]["dphi_lo"] = 14.5  # > 2 sqrt(240 * 0.2) = 13.86
    assert "contact.dphi_lo = 14.5 > 13.856" in _error(tmp_path, r)
    r["contact"]["dphi_lo"] = 13.0
    r["contact"]["dphi_hi"] = 50.0  # < 2 sqrt(360 * 1.8) = 50.9
    assert "contact.dphi_hi = 50.0 < 50.91" in _error(tmp_path, r)


def test_derived_dphi_used_when_not_given(tmp_path):
    r = _raw()
    r["contact"]["k_range"] = [240.0, 360.0]
    del r["contact"]["dphi_lo"], r["contact"]["dphi_hi"]
    sc = load_scenario(_write(tmp_path, r))
    assert sc.dphi_bounds() == pytest.approx(dphi_interval("quadratic", 240.0, 360.0, 0.2, 1.8))


def test_neither_k_range_nor_dphi(tmp_path):
    r = _raw()
    del r["contact"]["dphi_lo"], r["contact"]["dphi_hi"], r["contact"]["k_range"]
    assert "give contact.k_range" in _error(tmp_path, r)


def test_true_k_outside_k_range_rejected_unless_allowed(tmp_path):
    r = _raw()
    r["contact"]["k_range"] = [240.0, 360.0]
    r["contact"]["k"] = 600.0
    msg = _error(tmp_path, r)
    assert "contact.k = 600" in msg and "allow_k_outside_range" in msg
    r["contact"]["allow_k_outside_range"] = True
    sc = load_scenario(_write(tmp_path, r))
    assert sc.k_outside_range


def test_scheduled_k_outside_k_range_and_k_hat_outside(tmp_path):
    r = _raw()
    r["contact"]["k_range"] = [240.0, 360.0]
    r["contact"]["k_schedule"] = [[10.0, 300.0], [20.0, 500.0]]
    assert "k_schedule at t = 20.0 = 500" in _error(tmp_path, r)
    r["contact"]["k_schedule"] = []
    r["contact"]["k_hat"] = 200.0
    assert "k_hat in k_range fails" in _error(tmp_path, r)


def test_bad_k_schedule(tmp_path):
    r = _raw()
    r["contact"]["k_schedule"] = [[10.0, 300.0], [5.0, 320.0]]
    assert "k_schedule times must increase" in _error(tmp_path, r)
    r["contact"]["k_schedule"] = [[10.0, -1.0]]
    assert "k_schedule[0] must be [t >= 0, k > 0]" in _error(tmp_path, r)


def test_a_disturbance_bound_is_required(tmp_path):
    r = _raw()
    r["controller"] = "paper"  # the robust profile needs design.current_max, and derives its bound from it
    del r["dynamic"]["delta_bar"]
    del r["design"]
    assert "give dynamic.delta_bar, or dynamic.disturbance.current_max" in _error(tmp_path, r)


def test_delta_bar_below_the_scenarios_own_current_is_rejected_naming_the_dof(tmp_path):
    r = _raw()
    r["controller"] = "paper"  # the paper rows' given delta_bar (the robust rows derive theirs)
    r["design"]["allow_outside"] = True  # 0.3 m/s is beyond the file's design current
    r["current"]["amplitude"] = [0.1, 0.1, 0.3]  # heave drag at 0.3 m/s is far above delta_bar
    msg = _error(tmp_path, r, assemble_too=True)
    assert "fails for DOF heave" in msg and "dynamic.delta_bar" in msg


def test_derived_delta_bar_covers_the_own_current_and_scales_with_model_error(tmp_path):
    r = _raw()
    del r["dynamic"]["delta_bar"]
    r["dynamic"]["disturbance"] = {"current_max": [0.1, 0.1, 0.1], "model_error": 0.2}
    asm = assemble(load_scenario(_write(tmp_path, r)))
    plain = disturbance_bound(asm.model_nominal, asm.q0, [0.1, 0.1, 0.1], 0.0)
    assert np.all(asm.delta_bar >= plain) and np.all(asm.delta_bar[:3] >= 1.2 * plain[:3] - 1e-12)
    assert (
        plain[2] > plain[0] > 0
    )  # heave drag is the largest (measured, the issue's [3.3, 2.6, 6.2] N shape)


def test_current_max_auto_derives_the_bound_from_the_scenarios_own_current_peak(tmp_path):
    r = _raw()
    del r["dynamic"]["delta_bar"]
    r["current"] = {
        "amplitude": [0.3, 0.0, 0.1],
        "bias": [0.05, 0.0, 0.0],
        "gusts": {"std": [0.0, 0.02, 0.0]},
    }
    r["dynamic"]["disturbance"] = {"current_max": "auto", "model_error": 0.0}
    r["controller"] = "paper"  # 'auto' (the run's own current) is the paper profile's; the robust rows
    r["design"]["allow_outside"] = True  # take design.current_max, here beyond it
    asm = assemble(load_scenario(_write(tmp_path, r)))
    peak = [0.35, 0.06, 0.1]  # |bias| + |amplitude| + 3 gust std per axis
    assert np.allclose(asm.delta_bar, disturbance_bound(asm.model_nominal, asm.q0, peak, 0.0), rtol=1e-12)
    r["dynamic"]["disturbance"]["current_max"] = "peak"
    assert "must be a list [3] or 'auto'" in _error(tmp_path, r)


def test_initial_offsets_outside_their_bounds(tmp_path):
    r = _raw()
    r["initial"] = {"position_error": [0.0, 0.12]}  # |e_z(0)| = 0.12 > 0.1
    assert "e_z(0)" in _error(tmp_path, r, assemble_too=True)
    r["initial"] = {"orientation_error": [0.0, 0.25, 0.0]}  # e_o2(0) = sin(0.25) = 0.247 > 0.2
    assert "e_o2(0)" in _error(tmp_path, r, assemble_too=True)


def test_initial_offsets_reach_the_initial_errors(tmp_path):
    r = _raw()
    r["dynamic"]["delta_bar"] = [10.0] * 6 + [1.0] * 4  # a turned vehicle meets the current differently
    r["initial"] = {
        "position_error": [0.02, -0.03],
        "orientation_error": [0.0, 0.0, 0.1],
        "velocity": [0.01] + [0.0] * 9,
    }
    asm = assemble(load_scenario(_write(tmp_path, r)))
    assert asm.e0[1:3] == pytest.approx([0.02, -0.03], abs=1e-9)
    assert asm.e0[5] == pytest.approx(math.sin(0.1), abs=1e-9)
    assert asm.zeta0[0] == 0.01


def test_yaml_errors_unknown_keys_and_types_are_one_line_with_file_and_line(tmp_path):
    p = tmp_path / "bad.yaml"
    text = open(resolve_scenario_path("paper")).read()
    p.write_text(text.replace("  gamma: 0.5", "  gama: 0.5"))
    with pytest.raises(ScenarioError) as ei:
        load_scenario(str(p))
    line = next(i for i, ln in enumerate(p.read_text().splitlines(), 1) if "gama:" in ln)
    assert str(ei.value).startswith(f"{p}:{line}: unknown parameter 'kinematic.gama'")
    assert "did you mean 'kinematic.gamma'" in str(ei.value)
    p.write_text(text.replace("  gamma: 0.5", "  gamma: fast"))
    with pytest.raises(ScenarioError, match=r"bad.yaml:\d+: parameter 'kinematic.gamma' must be a number"):
        load_scenario(str(p))
    p.write_text(text.replace("  law: quadratic", "  law: quadratik"))
    with pytest.raises(ScenarioError, match="did you mean 'quadratic'"):
        load_scenario(str(p))


def test_old_forms_mean_what_they_meant(tmp_path):
    old = load_scenario("paper")
    r = _raw()
    r["force"]["f_d"] = {"type": "constant", "value": r["force"]["f_d"]}
    r["current"].update({"omega": [r["current"]["omega"]] * 3, "phase": [0.0] * 3, "bias": [0.0] * 3})
    new = load_scenario(_write(tmp_path, r))
    for t in np.linspace(0.0, 60.0, 61):
        assert old.force.f_d.at(t) == new.force.f_d.at(t)
        assert np.array_equal(current_model(old)(t), current_model(new)(t))


def test_v2_keys_round_trip_through_the_typed_scenario():
    r = _raw()
    r2 = copy.deepcopy(r)
    r2["current"]["gusts"] = {"std": [0.01, 0.02, 0.0], "tau": 4.0, "seed": 3}
    r2["design"]["current_max"] = [0.2, 0.2, 0.2]  # the gusts' 3 std on top of the 0.1 m/s sinusoid
    r2["sensor"]["bias"] = [0.01, 0, 0, 0, 0, 0]
    sc = scenario_from_dict(r2)
    assert sc.current.gusts.tau == 4.0 and sc.current.gusts.seed == 3
    assert sc.sensor.bias[0] == 0.01 and sc.current.omega.shape == (3,)
