"""The robust profile's conditions on a scenario (derivation notes D29, D30), each where it must hold and
where it must fail, with the numbers in one located line: the initial force certified whatever the first
sample's noise, a stiffness step that keeps f_d inside the force bounds, the true current inside the
design envelope (or a study beyond it that says so)."""

import pytest

from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario
from uvms_scenario.schema import ScenarioError

# wider stiffness intervals (their Phi' bounds derived: paper.yaml's explicit ones cover [240, 360] only)
WIDE = {"contact.k_range": [180.0, 360.0], "contact.dphi_lo": None, "contact.dphi_hi": None}
WIDER = {"contact.k_range": [100.0, 360.0], "contact.dphi_lo": None, "contact.dphi_hi": None}


def _paper(**overrides):
    return load_scenario("paper").with_overrides(overrides)


def test_the_paper_scenario_starts_certified_and_a_wider_stiffness_interval_does_not():
    assemble(_paper())  # the estimate's first interval [0.36, 0.54] N inside (0.3, 1.5) N
    with pytest.raises(
        ScenarioError, match=r"initial force certified fails.*\[0\.27, 0\.54\].*\(0\.3, 1\.5\)"
    ):
        assemble(_paper(**WIDE))  # k_lo chi0^2 = 0.27 N < f_d - Mlo_f
    # the paper profile takes the raw force and states no certificate: not checked
    assemble(_paper(**WIDE, controller="paper"))


def test_a_noisier_sensor_is_rejected_where_the_kinematics_cannot_bound_the_first_sample():
    # k_range [240, 360]: the contact law bounds the first sample, 10 % noise (5 sigma = 0.5 N) passes
    assemble(_paper(**{"design.ft_noise_std": 0.1}))
    # a wide k_range: the noise decides, f0 = 0.45 N minus twice the 5-sigma bound leaves the bounds
    with pytest.raises(ScenarioError, match="initial force certified fails"):
        assemble(_paper(**{"design.ft_noise_std": 0.1, **WIDER}))


def test_a_stiffness_step_that_pushes_f_d_out_of_its_bounds_at_once_is_rejected():
    sc = load_scenario("wall_patch")
    assemble(sc)  # 300 -> 420 -> 200 N/m^2: f_d x 1.4 = 1.4 N < 1.5 N
    with pytest.raises(ScenarioError, match=r"stiffness step .* t = 20 s: k 300 -> 450 .* 1\.5 N at once"):
        assemble(sc.with_overrides({"contact.k_schedule": [[20.0, 450.0], [40.0, 200.0]]}))


def test_a_current_beyond_the_design_is_rejected_unless_the_scenario_says_it_is_a_study_beyond_it():
    with pytest.raises(
        ScenarioError, match=r"current inside the design fails on z: .* 0\.3 m/s > design\.current_max 0\.15"
    ):
        _paper(**{"current.amplitude": [0.1, 0.1, 0.3]})
    sc = _paper(**{"current.amplitude": [0.1, 0.1, 0.3], "design.allow_outside": True})
    assert sc.outside_design and sc.current_outside_design and not _paper().outside_design


def test_the_robust_profile_needs_its_design_envelope():
    raw_overrides = {"design.current_max": None}
    with pytest.raises(
        ScenarioError, match="design.current_max: the robust controller needs the current box"
    ):
        _paper(**raw_overrides)
    _paper(**raw_overrides, controller="paper")  # the paper profile takes dynamic.delta_bar
