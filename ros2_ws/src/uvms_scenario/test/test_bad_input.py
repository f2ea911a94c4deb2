"""The bad scenario files seen in the field, each a ScenarioError from load_scenario (or assemble) with one
'FILE:LINE: ...' line naming the key: before, each was a Python traceback or a misleading message
(tests/test_input_fuzz.py finds such files by mutation; these are the named cases)."""

import re
import warnings

import pytest
import yaml

from uvms_model.model_params import default_params_path
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario, resolve_scenario_path, thaw
from uvms_scenario.schema import ScenarioError

PAPER = resolve_scenario_path("paper")


def paper():
    with open(PAPER) as fh:
        return yaml.safe_load(fh)


def problem(tmp_path, raw=None, data=None):
    """The one-line message of a bad file (written from raw, or the bytes data), with no warning."""
    p = tmp_path / "bad.yaml"
    p.write_bytes(data if data is not None else yaml.safe_dump(raw, sort_keys=False).encode())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy warning fails the test
        with pytest.raises(ScenarioError) as info:
            assemble(load_scenario(str(p)))
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{p}:"), msg
    return msg, p


def line_of(p, text):
    return 1 + next(i for i, ln in enumerate(p.read_text().splitlines()) if ln.lstrip().startswith(text))


@pytest.mark.parametrize(
    "vector, value, words",
    [
        ("n_s_I", [0.0, 0.0, 0.0], "contact.plane.n_s_I non-zero fails"),
        ("t1_I", [2.0, 0.0, 0.0], "contact.plane.t1_I not parallel to contact.plane.n_s_I fails"),
        ("t2_I", [0.0, 1.0, 0.0], "contact.plane.t2_I has a component along n_s_I x t1_I fails"),
        ("n_s_I", [1.0, float("nan"), 0.0], "parameter 'contact.plane.n_s_I' must be finite"),
        ("t1_I", [0.0, [1.0], 0.0], "parameter 'contact.plane.t1_I' entries must be numbers"),
        ("p_s_I", "autom", "parameter 'contact.plane.p_s_I' must be a list [3] or 'auto', got 'autom'"),
    ],
)
def test_plane_vectors_that_cannot_make_a_plane(tmp_path, vector, value, words):
    raw = paper()
    raw["contact"]["plane"][vector] = value
    msg, p = problem(tmp_path, raw)
    assert words in msg and msg.startswith(f"{p}:{line_of(p, vector + ':')}: "), msg


def test_nested_lists_inside_vectors_and_matrices(tmp_path):
    raw = paper()
    raw["plant"]["q_guess"][3] = [0.0, 1.0]
    msg, p = problem(tmp_path, raw)
    assert "parameter 'plant.q_guess' entries must be numbers, got [0.0, 1.0]" in msg
    raw = paper()
    raw["trajectory"]["R_d_IE"] = [[1, 0, 0], [0, 1], [0, 0, 1]]
    msg, p = problem(tmp_path, raw)
    assert "parameter 'trajectory.R_d_IE' must be a 3x3 matrix" in msg


def test_a_misspelt_or_missing_model_parameter_file(tmp_path):
    raw = paper()
    raw["plant"]["nominal_params_file"] = "defualt"
    msg, p = problem(tmp_path, raw)
    assert msg.startswith(f"{p}:{line_of(p, 'nominal_params_file:')}: ")
    assert "'plant.nominal_params_file' = 'defualt': no such file" in msg and "did you mean 'default'" in msg


def test_a_model_parameter_file_or_override_the_model_cannot_be_built_from(tmp_path):
    broken = tmp_path / "model.yaml"
    broken.write_text("vehicle: [1, 2\n")
    raw = paper()
    raw["plant"]["true_params_file"] = str(broken)
    msg, p = problem(tmp_path, raw)
    assert "parameter 'plant.true_params_file'" in msg and "YAML syntax error" in msg
    raw = paper()
    raw["plant"]["true_overrides"] = {"vehicle": 3.0}
    msg, p = problem(tmp_path, raw)
    assert msg.startswith(f"{p}:{line_of(p, 'true_overrides:')}: parameter 'plant.true_overrides': "), msg


def test_a_model_file_with_an_arm_of_other_than_four_joints_is_refused_in_one_line(tmp_path):
    """The model layer builds any n (uvms_model test_arm_of_any_length); a scenario, whose per-DOF
    vectors, messages and nodes are the 4-joint arm's, says so instead of failing on a shape later."""
    model = yaml.safe_load(open(default_params_path()))
    arm = model["arm"]
    arm["bodies"] = arm["bodies"][:4]  # the base and 3 moving links
    arm["dh"] = arm["dh"][:2] + arm["dh"][3:]
    for key in ("joint_armature", "joint_lower", "joint_upper", "effort_limit", "velocity_limit"):
        arm[key] = arm[key][:3]
    model["tool"]["nominal_q_m"] = model["tool"]["nominal_q_m"][:3]
    three = tmp_path / "three_joints.yaml"
    three.write_text(yaml.safe_dump(model))
    raw = paper()
    raw["plant"]["true_params_file"] = str(three)
    msg, p = problem(tmp_path, raw)
    assert "parameter 'plant.true_params_file'" in msg and "an arm of 3 joints" in msg, msg
    assert "\n" not in msg


def test_bytes_that_are_not_utf8_name_their_line(tmp_path):
    data = open(PAPER, "rb").read().replace(b"name: paper", b"name: pap\xffer")
    msg, p = problem(tmp_path, data=data)
    assert re.match(rf"{re.escape(str(p))}:\d+: not UTF-8 text \(byte 0xff at offset \d+\)$", msg), msg


def test_a_section_given_a_value_says_so(tmp_path):
    raw = paper()
    raw["dynamic"] = "x"
    msg, p = problem(tmp_path, raw)
    assert "parameter 'dynamic' must be a mapping (a section: K_i, K_v," in msg and "got str 'x'" in msg
    assert "unknown parameter" not in msg


def test_an_empty_section_means_its_defaults(tmp_path):
    raw = paper()
    raw["initial"] = None  # `initial:` with nothing under it
    p = tmp_path / "ok.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    assert thaw(load_scenario(str(p)).source)["initial"] == thaw(load_scenario(PAPER).source)["initial"]


def test_a_nan_initial_force_is_one_line_without_numpy_warnings(tmp_path):
    raw = paper()
    raw["force"]["f0"] = float("nan")
    msg, _ = problem(tmp_path, raw)
    assert "parameter 'force.f0' must be finite, got nan" in msg
    raw = paper()
    raw["initial"] = {"velocity": [float("nan")] + [0.0] * 9}
    msg, _ = problem(tmp_path, raw)
    assert "parameter 'initial.velocity' must be finite, got nan" in msg


def test_truncated_files(tmp_path):
    data = open(PAPER, "rb").read()
    for cut in (0, 40, len(data) // 2, len(data) - 30):
        msg, _ = problem(tmp_path, data=data[:cut])
        assert msg  # one located line (checked in problem)


def test_rates_that_overflow_the_period_ratio(tmp_path):
    raw = paper()
    raw["rates"]["physics_dt"] = 5e-324
    msg, _ = problem(tmp_path, raw)
    assert "period is a multiple of physics_dt fails (ratio inf)" in msg
