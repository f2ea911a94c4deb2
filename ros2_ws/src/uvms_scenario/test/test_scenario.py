"""Parameter validation: one test per condition; the paper's printed set is rejected by name."""

import os

import pytest
import yaml

from uvms_scenario.assembly import check_initial_errors
from uvms_scenario.scenario import load_scenario, scenario_dir, validate_dict
from uvms_scenario.schema import ScenarioError

D = scenario_dir()


def _raw():
    with open(os.path.join(D, "paper.yaml")) as fh:
        return yaml.safe_load(fh)


def _expect(raw, fragment):
    with pytest.raises(ScenarioError) as ei:
        validate_dict(raw)
    assert fragment in str(ei.value), str(ei.value)


def test_default_scenarios_valid():
    for name in ("paper.yaml", "paper_hard.yaml"):
        load_scenario(os.path.join(D, name))


def test_paper_printed_rejected_names_condition():
    with pytest.raises(ScenarioError) as ei:
        load_scenario(os.path.join(D, "paper_printed.yaml"))
    assert "f_d - Mlo_f > f_min" in str(ei.value)


def test_contact_loss_condition():
    r = _raw()
    r["bounds"]["M_lo"][0] = 0.8
    _expect(r, "f_d - Mlo_f > f_min")


def test_excessive_force_condition():
    r = _raw()
    r["bounds"]["M_hi"][0] = 0.8
    _expect(r, "f_d + Mhi_f < f_max")


def test_f_min_positive():
    r = _raw()
    r["force"]["f_min"] = 0.0
    _expect(r, "force.f_min")


def test_f_min_below_f_max():
    r = _raw()
    r["force"]["f_min"] = 2.0
    _expect(r, "f_min < f_max")


def test_initial_force_error_inside_bounds():
    r = _raw()
    r["bounds"]["M_lo"][0] = 0.5
    r["force"]["f_min"] = 0.1  # e_f(0) = -0.55 < -0.5
    _expect(r, "-Mlo_f < e_f(0) < Mhi_f")


def test_initial_errors_full_vector():
    sc = load_scenario(os.path.join(D, "paper.yaml"))
    check_initial_errors(sc, [-0.55, 0, 0, 0, 0, 0])
    with pytest.raises(ScenarioError, match="e_y"):
        check_initial_errors(sc, [-0.55, 0.1, 0, 0, 0, 0])  # on the bound is not strictly inside
    with pytest.raises(ScenarioError, match="e_o2"):
        check_initial_errors(sc, [-0.55, 0, 0, 0, -0.25, 0])


@pytest.mark.parametrize(
    "key,val,frag",
    [
        (("kinematic", "gamma"), -1.0, "kinematic.gamma"),
        (("kinematic", "alpha"), [1, 1, 0, 1, 1, 1], "kinematic.alpha"),
        (("bounds", "M_hi"), [0.5, 0.1, -0.1, 0.3, 0.2, 0.2], "bounds.M_hi"),
        (("dynamic", "rho"), [0.5] * 9, "dynamic.rho"),
        (("dynamic", "K_v"), [0.0] * 10, "dynamic.K_v"),
        (("contact", "k"), 0.0, "contact.k"),
        (("dynamic", "energy_cbf", "eta"), 10.0, "dynamic.energy_cbf.eta"),
        (("sensor", "noise_rel"), 2.0, "sensor.noise_rel"),
        (("rates", "controller_hz"), 300.0, "multiple of physics_dt"),
        (("contact", "law"), "plastic", "contact.law"),
    ],
)
def test_positive_gains_and_ranges(key, val, frag):
    r = _raw()
    cur = r
    for k in key[:-1]:
        cur = cur[k]
    cur[key[-1]] = val
    _expect(r, frag)


def test_dphi_bounds_ordered():
    r = _raw()
    r["contact"]["k_range"] = None  # the old form: explicit bounds only
    r["contact"]["dphi_lo"] = 60.0
    _expect(r, "dPhi_lo <= dPhi_hi")


def test_unknown_and_missing_keys():
    r = _raw()
    r["kinematic"]["gama"] = 1.0
    _expect(r, "unknown parameter 'kinematic.gama'")
    r = _raw()
    del r["force"]["f_d"]
    _expect(r, "missing required parameter 'force.f_d'")


def test_type_errors():
    r = _raw()
    r["kinematic"]["cbf_enabled"] = "yes"
    _expect(r, "kinematic.cbf_enabled")
