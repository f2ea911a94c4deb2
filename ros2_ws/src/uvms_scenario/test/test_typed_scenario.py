"""The loaded Scenario is typed and immutable; derived values live in the assembly, computed once."""

import dataclasses
import typing

import numpy as np
import pytest

from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import (
    SCHEMA,
    ContactLaw,
    ContactWrenchMode,
    Scenario,
    TrajectoryShape,
    load_scenario,
    resolve_scenario_path,
    scenario_dir,
)
from uvms_scenario.schema import OPTIONAL, ScenarioError, key_field, schema_of


def leaf_paths(cls, prefix=""):
    """Dotted attribute paths of every leaf field of the typed tree (path and source excluded)."""
    out = []
    for fld in dataclasses.fields(cls):
        if fld.name in ("path", "source"):
            continue
        hint = typing.get_type_hints(cls)[fld.name]
        nested = dataclasses.is_dataclass(hint)
        out += leaf_paths(hint, f"{prefix}{fld.name}.") if nested else [prefix + fld.name]
    return out


def test_every_typed_field_is_a_scenario_key_declared_once():
    # SCHEMA is collected from the fields' key_field() declarations: every leaf field is a key, no other
    assert list(SCHEMA) == leaf_paths(Scenario)
    assert SCHEMA["contact.law"].range == tuple(m.value for m in ContactLaw)  # choices from the enum
    assert SCHEMA["dynamic.rho"].type is list and SCHEMA["dynamic.rho"].length == 10
    assert SCHEMA["contact.k_range"].default is OPTIONAL
    sc = load_scenario("paper")
    for key in SCHEMA:  # the attribute path reads the file's (completed) value
        obj = sc
        for part in key.split("."):
            obj = getattr(obj, part)
        raw = sc.source
        for part in key.split("."):
            raw = raw[part]
        if isinstance(obj, np.ndarray):  # (current.omega: a scalar is broadcast to the three axes)
            assert np.array_equal(obj, np.broadcast_to(np.array(raw, float), obj.shape)), key
        elif hasattr(obj, "value") and not isinstance(obj, (bool, int, float)):
            assert obj.value == raw, key
        elif key == "contact.plane.p_s_I":
            assert obj is None and raw == "auto"
        elif not isinstance(raw, tuple) and not hasattr(raw, "keys"):
            assert obj == raw, key


def test_a_field_without_its_key_declaration_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Section:
        a: float = key_field("declared", 1.0)
        b: float  # not declared

    with pytest.raises(TypeError, match="Section.b: a field without default needs key_field"):
        schema_of(Section)


def test_choices_are_enums():
    sc = load_scenario("paper")
    assert sc.contact.law is ContactLaw.QUADRATIC
    assert sc.trajectory.type is TrajectoryShape.FIGURE8
    assert sc.dynamic.contact_wrench is ContactWrenchMode.NORMAL


def test_scenario_is_immutable():
    sc = load_scenario("paper")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.dynamic.velocity_cbf.alpha = 1.0
    with pytest.raises(ValueError):  # arrays are read-only
        sc.bounds.M_lo[0] = 1.0
    with pytest.raises(TypeError):  # the source mapping too
        sc.source["duration"] = 1.0


def test_assembly_does_not_write_back():
    sc = load_scenario("paper")
    before = repr(sc)
    asm = assemble(sc)
    assert repr(sc) == before
    assert asm.scenario is sc
    with pytest.raises(ValueError):
        asm.q0[0] = 1.0
    # derived values: the plane through the tip at q_guess, the reference starting at the tip at q0
    assert sc.contact.plane.p_s_I is None
    p_e0, _ = asm.model_true.forward_kinematics(np.array(asm.q0))
    assert np.allclose(asm.reference.at(0.0).p_d_t, asm.plane.tangential(p_e0), atol=1e-15)


def test_with_overrides_revalidates():
    sc = load_scenario("paper")
    sc2 = sc.with_overrides({"kinematic.gamma": 2.0})
    assert sc2.kinematic.gamma == 2.0 and sc.kinematic.gamma == 0.5
    with pytest.raises(ScenarioError, match="kinematic.gamma"):
        sc.with_overrides({"kinematic.gamma": -1.0})


def test_files_found_by_name_through_the_package_index_or_by_path(tmp_path):
    path = resolve_scenario_path("paper")
    assert path.startswith(scenario_dir()) and "/share/uvms_scenario/scenarios/" in path
    assert load_scenario(path).name == "paper"
    with pytest.raises(ScenarioError, match="not found"):
        resolve_scenario_path("no_such_scenario")
    with pytest.raises(ScenarioError, match="not found"):
        resolve_scenario_path(str(tmp_path / "missing.yaml"))


def test_yaml_syntax_error_is_one_line_with_the_line_number(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: x\nduration: [1.0\n")
    with pytest.raises(ScenarioError) as ei:
        load_scenario(str(p))
    msg = str(ei.value)
    assert "\n" not in msg and f"{p}:" in msg and "YAML syntax error" in msg
