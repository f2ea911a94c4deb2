"""Desired-force profiles f_d(t): analytic derivative, C1 continuity, vectorised = scalar, exact extrema,
YAML round trip, and one test per parse error (the key and the suggestion are in the message).

Tolerances (stated once):
  derivative   |central difference (h = 1e-6) - f_dot| <= 1e-6 * max(1, max|f_dot|); sample times are kept
               at least 2h away from the breakpoints (a difference quotient straddling a jump of f'' has an
               O(h f'') error, which is not the derivative's error);
  continuity   left/right limits (t = b -+ 1e-9) of f and f_dot within 1e-6;
  vectorised   |values(t) - at(t)| <= 1e-12 * max(1, |f|);
  extrema      a 1e5-point dense sampling never beats the exact extremum by more than 1e-12 and comes
               within 1e-6 of it; interior sine extrema at the analytic time within 1e-9 s.
"""

import math

import numpy as np
import pytest
import yaml

from uvms_scenario.force_profile import (
    ConstantForce,
    ForceProfileType,
    RampForce,
    SineForce,
    StepsForce,
    parse_force_profile,
)
from uvms_scenario.schema import ScenarioError

H = 1e-6

CONST = ConstantForce(20.0)
RAMP_UP = RampForce(10.0, 30.0, 2.0, 7.0)
RAMP_DOWN = RampForce(40.0, 5.0, 0.0, 0.5)
SINE = SineForce(25.0, 5.0, 2.0, 0.3)
SINE_NEG = SineForce(25.0, -4.0, 0.7, -1.0)
SINE_STILL = SineForce(25.0, 5.0, 0.0, 1.0)
# times[2] - times[1] == smooth: the first transition ends exactly where the second starts
STEPS = StepsForce((0.0, 3.0, 4.5, 9.0), (20.0, 35.0, 10.0, 25.0), 1.5)
STEPS_LATE = StepsForce((1.0, 1.2, 6.0), (15.0, 5.0, 5.0), 0.4)  # a zero step too
STEPS_ONE = StepsForce((0.0,), (12.0,), 0.5)

PROFILES = {
    "const": CONST,
    "ramp_up": RAMP_UP,
    "ramp_down": RAMP_DOWN,
    "sine": SINE,
    "sine_neg": SINE_NEG,
    "sine_still": SINE_STILL,
    "steps": STEPS,
    "steps_late": STEPS_LATE,
    "steps_one": STEPS_ONE,
}
ALL = pytest.mark.parametrize("name", list(PROFILES))


def _breakpoints(p):
    """Where the piecewise formula changes (the C1 joints)."""
    if isinstance(p, RampForce):
        return [p.t0, p.t1]
    if isinstance(p, StepsForce):
        return [b for t in p.times[1:] for b in (t, t + p.smooth)]
    return []


def _rate_scale(p):
    """max |f_dot| of a profile, analytic (smoothstep: max s' = 1.5)."""
    if isinstance(p, RampForce):
        return 1.5 * abs(p.end - p.start) / (p.t1 - p.t0)
    if isinstance(p, StepsForce):
        steps = [abs(b - a) for a, b in zip(p.values[:-1], p.values[1:])]
        return 1.5 * max(steps, default=0.0) / p.smooth
    if isinstance(p, SineForce):
        return abs(p.amplitude) * p.omega
    return 0.0


def _sample_times(p, seed=0):
    """Random times over [-1, 15] plus times near (not on, >= 2h from) every breakpoint."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1.0, 15.0, 3000)
    bps = _breakpoints(p)
    if isinstance(p, SineForce) and p.omega > 0:  # near the critical points too (no joints there)
        bps = [(math.pi / 2 + k * math.pi - p.phase) / p.omega for k in range(-2, 12)]
    near = [b + s * d for b in bps for d in (3e-6, 1e-5, 1e-4, 1e-3, 1e-2) for s in (-1.0, 1.0)]
    near += [b + s * rng.uniform(2 * H, 0.05) for b in bps for s in (-1.0, 1.0) for _ in range(20)]
    t = np.concatenate([t, near])
    if bps:
        t = t[np.min(np.abs(t[:, None] - np.array(bps)[None, :]), axis=1) >= 2 * H]
    return t


# ------------------------------------------------------------------------------------------------------
# derivative, continuity, semantics


@ALL
def test_derivative_matches_central_difference(name):
    p = PROFILES[name]
    tol = 1e-6 * max(1.0, _rate_scale(p))
    worst = 0.0
    for t in _sample_times(p):
        t = float(t)
        fd = (p.at(t + H)[0] - p.at(t - H)[0]) / (2 * H)
        worst = max(worst, abs(fd - p.at(t)[1]))
    assert worst <= tol, f"{name}: max |FD - f_dot| = {worst:.3g} > {tol:.3g}"


@ALL
def test_c1_across_breakpoints(name):
    p = PROFILES[name]
    eps = 1e-9
    for b in _breakpoints(p) + [0.0]:
        (fl, dl), (fm, dm), (fr, dr) = p.at(b - eps), p.at(b), p.at(b + eps)
        assert abs(fl - fr) <= 1e-6 and abs(fm - fl) <= 1e-6, (name, b, fl, fm, fr)
        assert abs(dl - dr) <= 1e-6 and abs(dm - dl) <= 1e-6, (name, b, dl, dm, dr)


def test_ramp_semantics():
    p = RAMP_UP
    assert p.at(-5.0) == (10.0, 0.0) and p.at(2.0) == (10.0, 0.0)
    assert p.at(7.0) == (30.0, 0.0) and p.at(1e6) == (30.0, 0.0)
    f, f_dot = p.at(4.5)  # midpoint: s = 1/2, s' = 3/2
    assert f == pytest.approx(20.0, abs=1e-12)
    assert f_dot == pytest.approx(1.5 * 20.0 / 5.0, abs=1e-12)
    f, _ = p.at(3.0)  # x = 0.2: s = 3 * 0.04 - 2 * 0.008 = 0.104
    assert f == pytest.approx(10.0 + 20.0 * 0.104, abs=1e-12)


def test_steps_semantics():
    p = STEPS
    assert p.at(-1.0) == (20.0, 0.0)  # values[0] also before times[0]
    assert p.at(0.0) == (20.0, 0.0) and p.at(2.999) == (20.0, 0.0)
    assert p.at(3.0) == (20.0, 0.0)  # a transition starts at times[i] from values[i-1] ...
    assert p.at(3.0 + 1.5) == (35.0, 0.0)  # ... and reaches values[i] after `smooth` seconds
    f, f_dot = p.at(3.75)
    assert f == pytest.approx(27.5, abs=1e-12)
    assert f_dot == pytest.approx(1.5 * 15.0 / 1.5, abs=1e-12)
    f, f_dot = p.at(4.5 + 0.75)  # the second transition starts where the first ends
    assert f == pytest.approx(22.5, abs=1e-12) and f_dot == pytest.approx(-1.5 * 25.0 / 1.5, abs=1e-12)
    assert p.at(8.0) == (10.0, 0.0) and p.at(9.0) == (10.0, 0.0)
    assert p.at(10.5) == (25.0, 0.0) and p.at(1e6) == (25.0, 0.0)
    assert STEPS_ONE.at(-3.0) == (12.0, 0.0) and STEPS_ONE.at(100.0) == (12.0, 0.0)


def test_sine_and_constant_semantics():
    t = 1.234
    f, f_dot = SINE.at(t)
    assert f == pytest.approx(25.0 + 5.0 * math.sin(2.0 * t + 0.3), abs=1e-12)
    assert f_dot == pytest.approx(10.0 * math.cos(2.0 * t + 0.3), abs=1e-12)
    assert SINE_STILL.at(t) == (25.0 + 5.0 * math.sin(1.0), 0.0)
    assert CONST.at(t) == (20.0, 0.0)


@ALL
def test_scalar_path_returns_python_floats(name):
    f, f_dot = PROFILES[name].at(3.3)
    assert type(f) is float and type(f_dot) is float


def test_type_tags():
    assert CONST.type is ForceProfileType.CONSTANT and ConstantForce.type is ForceProfileType.CONSTANT
    assert RAMP_UP.type is ForceProfileType.RAMP
    assert SINE.type is ForceProfileType.SINE
    assert STEPS.type is ForceProfileType.STEPS
    assert [m.value for m in ForceProfileType] == ["constant", "ramp", "sine", "steps"]


def test_steps_values_is_levels_and_vectorised_evaluation():
    assert STEPS.values == (20.0, 35.0, 10.0, 25.0) and STEPS.values[1] == 35.0 and len(STEPS.values) == 4
    f, f_dot = STEPS.values(np.array([3.75]))
    assert f[0] == STEPS.at(3.75)[0] and f_dot[0] == STEPS.at(3.75)[1]


# ------------------------------------------------------------------------------------------------------
# vectorised = scalar


@ALL
def test_values_equals_at(name):
    p = PROFILES[name]
    t = np.concatenate([_sample_times(p, seed=1), _breakpoints(p), [-10.0, 0.0, 1e4]])
    f, f_dot = p.values(t)
    assert f.shape == t.shape and f_dot.shape == t.shape
    ref = np.array([p.at(float(x)) for x in t])
    assert np.all(np.abs(f - ref[:, 0]) <= 1e-12 * np.maximum(1.0, np.abs(ref[:, 0])))
    assert np.all(np.abs(f_dot - ref[:, 1]) <= 1e-12 * np.maximum(1.0, np.abs(ref[:, 1])))
    f2, f_dot2 = p.values(t[:12].reshape(3, 4))  # shape kept
    assert (
        f2.shape == (3, 4)
        and np.array_equal(f2.ravel(), f[:12])
        and np.array_equal(f_dot2.ravel(), f_dot[:12])
    )
    f0, f_dot0 = p.values(2.5)  # 0-d
    assert np.shape(f0) == () and abs(float(f0) - p.at(2.5)[0]) <= 1e-12 * max(1.0, abs(p.at(2.5)[0]))


# ------------------------------------------------------------------------------------------------------
# extrema


def _intervals(p, seed):
    rng = np.random.default_rng(seed)
    out = [(0.0, 12.0), (-2.0, 15.0), (3.3, 3.3)]
    out += [tuple(sorted(rng.uniform(-1.0, 14.0, 2))) for _ in range(6)]
    for b in _breakpoints(p):  # starting / ending inside a transition or exactly on a joint
        out += [(b - 0.3, b + 0.2), (b, b + 1.0), (b - 1.0, b)]
    return out


@ALL
def test_extrema_against_dense_sampling(name):
    p = PROFILES[name]
    for t_start, t_end in _intervals(p, seed=2):
        (t_lo, f_lo), (t_hi, f_hi) = p.extrema(t_start, t_end)
        assert t_start <= t_lo <= t_end and t_start <= t_hi <= t_end
        assert abs(p.at(t_lo)[0] - f_lo) <= 1e-12 and abs(p.at(t_hi)[0] - f_hi) <= 1e-12
        dense, _ = p.values(np.linspace(t_start, t_end, 100_001))
        where = f"{name} on [{t_start}, {t_end}]"
        assert dense.min() >= f_lo - 1e-12, (where, dense.min(), f_lo)
        assert dense.max() <= f_hi + 1e-12, (where, dense.max(), f_hi)
        assert dense.min() - f_lo <= 1e-6, (where, dense.min(), f_lo)
        assert f_hi - dense.max() <= 1e-6, (where, dense.max(), f_hi)


def test_sine_interior_extrema_at_the_right_time():
    # 2 t + 0.3 = pi/2 inside [0, 2]; the minimum (2 t + 0.3 = 3 pi/2 -> t = 2.206) is outside: end point
    (t_lo, f_lo), (t_hi, f_hi) = SINE.extrema(0.0, 2.0)
    assert t_hi == pytest.approx((math.pi / 2 - 0.3) / 2.0, abs=1e-9) and f_hi == pytest.approx(
        30.0, abs=1e-12
    )
    assert t_lo == 2.0 and f_lo == SINE.at(2.0)[0]
    (t_lo, f_lo), _ = SINE.extrema(1.0, 3.0)
    assert t_lo == pytest.approx((3 * math.pi / 2 - 0.3) / 2.0, abs=1e-9) and f_lo == pytest.approx(
        20.0, abs=1e-12
    )
    # negative amplitude: the maximum is where sin = -1
    (t_lo, f_lo), (t_hi, f_hi) = SINE_NEG.extrema(0.0, 10.0)
    assert t_lo == pytest.approx((math.pi / 2 + 1.0) / 0.7, abs=1e-9) and f_lo == pytest.approx(
        21.0, abs=1e-12
    )
    assert t_hi == pytest.approx((3 * math.pi / 2 + 1.0) / 0.7, abs=1e-9) and f_hi == pytest.approx(
        29.0, abs=1e-12
    )
    # many periods: the earliest extremum is reported
    (t_lo, _), (t_hi, _) = SineForce(0.0, 1.0, 3.0).extrema(0.0, 20.0)
    assert t_hi == pytest.approx(math.pi / 6, abs=1e-9) and t_lo == pytest.approx(math.pi / 2, abs=1e-9)


def test_monotone_extrema_at_end_points_and_joints():
    assert RAMP_UP.extrema(3.0, 5.0) == ((3.0, RAMP_UP.at(3.0)[0]), (5.0, RAMP_UP.at(5.0)[0]))
    assert RAMP_DOWN.extrema(-1.0, 3.0) == ((0.5, 5.0), (-1.0, 40.0))  # earliest time on a tie
    (t_lo, f_lo), (t_hi, f_hi) = STEPS.extrema(0.0, 20.0)
    assert (t_lo, f_lo) == (4.5 + 1.5, 10.0) and (t_hi, f_hi) == (4.5, 35.0)
    assert CONST.extrema(1.0, 2.0) == ((1.0, 20.0), (1.0, 20.0))


def test_extrema_rejects_reversed_interval():
    with pytest.raises(ValueError):
        SINE.extrema(2.0, 1.0)


# ------------------------------------------------------------------------------------------------------
# YAML form


@ALL
def test_to_source_round_trip(name):
    p = PROFILES[name]
    src = p.to_source()
    assert parse_force_profile(src) == p
    assert parse_force_profile(yaml.safe_load(yaml.safe_dump({"f_d": src}))["f_d"]) == p


def test_constant_source_is_a_number_and_numbers_parse():
    assert CONST.to_source() == 20.0 and isinstance(CONST.to_source(), float)
    assert parse_force_profile(20) == CONST and parse_force_profile(20.0) == CONST
    assert parse_force_profile({"type": "constant", "value": 20}) == CONST
    assert parse_force_profile(np.float64(20.0)) == CONST


def test_yaml_exponent_string_is_a_number():
    # PyYAML (YAML 1.1) reads 5e1 as the string '5e1'; schema.py accepts it, so does the profile
    raw = yaml.safe_load("f_d: 5e1\nramp: {type: ramp, start: 1e1, end: 2e1, t0: 0, t1: 1e0}")
    assert raw["f_d"] == "5e1"
    assert parse_force_profile(raw["f_d"]) == ConstantForce(50.0)
    assert parse_force_profile(raw["ramp"]) == RampForce(10.0, 20.0, 0.0, 1.0)


def test_sine_phase_defaults_to_zero():
    p = parse_force_profile({"type": "sine", "mean": 20, "amplitude": 2, "omega": 1})
    assert p == SineForce(20.0, 2.0, 1.0, 0.0) and p.to_source()["phase"] == 0.0


def test_steps_first_interval_is_not_constrained_by_smooth():
    p = parse_force_profile({"type": "steps", "times": [0, 0.5, 3], "values": [1, 2, 3], "smooth": 1.0})
    assert p.at(0.4) == (1.0, 0.0) and p.at(1.5) == (2.0, 0.0)


# ------------------------------------------------------------------------------------------------------
# errors: one test per condition; the message names the dotted key


def _expect(value, *fragments, key=None):
    with pytest.raises(ScenarioError) as ei:
        parse_force_profile(value) if key is None else parse_force_profile(value, key=key)
    msg = str(ei.value)
    assert "\n" not in msg, msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


RAMP_SRC = {"type": "ramp", "start": 10.0, "end": 30.0, "t0": 2.0, "t1": 7.0}
SINE_SRC = {"type": "sine", "mean": 25.0, "amplitude": 5.0, "omega": 2.0}
STEPS_SRC = {"type": "steps", "times": [0.0, 3.0, 6.0], "values": [20.0, 35.0, 10.0], "smooth": 1.5}


def _with(src, **kw):
    out = dict(src)
    out.update(kw)
    return out


def test_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


@pytest.mark.parametrize("value", ["abc", None, [1.0, 2.0]])
def test_error_not_a_number_or_mapping(value):
    _expect(value, "parameter 'force.f_d'", "must be a number")


def test_error_bool_is_not_a_number():
    _expect(True, "parameter 'force.f_d'", "bool")


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_error_constant_not_finite(value):
    _expect(value, "parameter 'force.f_d'", "finite")


def test_error_type_missing():
    _expect({"value": 3.0}, "missing required parameter 'force.f_d.type'")


def test_error_type_not_a_string():
    _expect({"type": 3, "value": 3.0}, "parameter 'force.f_d.type'", "string")


@pytest.mark.parametrize(("typ", "suggestion"), [("sin", "sine"), ("step", "steps"), ("Ramp", "ramp")])
def test_error_type_unknown_did_you_mean(typ, suggestion):
    msg = _expect({"type": typ}, f"parameter 'force.f_d.type' = '{typ}'", f"(did you mean '{suggestion}'?)")
    assert "must be one of constant, ramp, sine, steps" in msg


def test_error_type_unknown_without_suggestion():
    msg = _expect({"type": "zzzz"}, "parameter 'force.f_d.type' = 'zzzz'", "constant, ramp, sine, steps")
    assert "did you mean" not in msg


@pytest.mark.parametrize(
    ("src", "bad", "suggestion"),
    [(SINE_SRC, "amplitud", "amplitude"), (RAMP_SRC, "t_1", "t1"), (STEPS_SRC, "smoth", "smooth")],
)
def test_error_unknown_field_did_you_mean(src, bad, suggestion):
    _expect(
        _with(src, **{bad: 1.0}), f"unknown parameter 'force.f_d.{bad}'", f"(did you mean '{suggestion}'?)"
    )


def test_error_unknown_field_without_suggestion():
    msg = _expect(_with(RAMP_SRC, colour=1.0), "unknown parameter 'force.f_d.colour'")
    assert "did you mean" not in msg


def test_error_field_of_another_type_is_unknown():
    _expect(_with(RAMP_SRC, omega=1.0), "unknown parameter 'force.f_d.omega'")


@pytest.mark.parametrize(
    ("src", "field"),
    [({"type": "constant"}, "value"), (RAMP_SRC, "t1"), (SINE_SRC, "omega"), (STEPS_SRC, "smooth")],
)
def test_error_missing_field(src, field):
    value = {k: v for k, v in src.items() if k != field}
    _expect(value, f"missing required parameter 'force.f_d.{field}'")


def test_error_field_not_a_number():
    _expect(_with(RAMP_SRC, t0="abc"), "parameter 'force.f_d.t0' must be a number", "str")


def test_error_field_bool_is_not_a_number():
    _expect(_with(SINE_SRC, mean=True), "parameter 'force.f_d.mean' must be a number", "bool")


@pytest.mark.parametrize(
    ("src", "field"), [(RAMP_SRC, "start"), (SINE_SRC, "amplitude"), (STEPS_SRC, "smooth")]
)
def test_error_field_not_finite(src, field):
    _expect(_with(src, **{field: math.inf}), f"parameter 'force.f_d.{field}' must be finite")
    _expect(_with(src, **{field: math.nan}), f"parameter 'force.f_d.{field}' must be finite")


def test_error_ramp_t1_not_after_t0():
    msg = _expect(_with(RAMP_SRC, t0=5, t1=2))
    assert msg == "parameter 'force.f_d.t1' must be > 'force.f_d.t0' (got t0=5, t1=2)"


def test_error_ramp_t1_equal_t0():
    _expect(_with(RAMP_SRC, t0=2.5, t1=2.5), "parameter 'force.f_d.t1' must be > 'force.f_d.t0'", "t0=2.5")


def test_error_ramp_t0_negative():
    _expect(_with(RAMP_SRC, t0=-1.0), "parameter 'force.f_d.t0' must be >= 0", "t0=-1")


def test_error_sine_omega_negative():
    _expect(_with(SINE_SRC, omega=-2.0), "parameter 'force.f_d.omega' must be >= 0", "omega=-2")


def test_error_steps_times_not_a_list():
    _expect(_with(STEPS_SRC, times=3.0), "parameter 'force.f_d.times' must be a list of numbers")


def test_error_steps_values_not_a_list():
    _expect(_with(STEPS_SRC, values="1, 2, 3"), "parameter 'force.f_d.values' must be a list of numbers")


def test_error_steps_empty():
    _expect(_with(STEPS_SRC, times=[], values=[]), "parameter 'force.f_d.times' must have at least 1 entry")


def test_error_steps_lengths_differ():
    _expect(
        _with(STEPS_SRC, values=[20.0, 35.0]),
        "parameter 'force.f_d.values' must have as many entries as 'force.f_d.times'",
        "2 values for 3 times",
    )


def test_error_steps_entry_not_a_number():
    _expect(_with(STEPS_SRC, times=[0.0, "x", 6.0]), "parameter 'force.f_d.times[1]' must be a number")


def test_error_steps_entry_not_finite():
    _expect(_with(STEPS_SRC, values=[20.0, 35.0, math.inf]), "parameter 'force.f_d.values[2]' must be finite")


def test_error_steps_times_not_increasing():
    _expect(
        _with(STEPS_SRC, times=[0.0, 6.0, 6.0]),
        "parameter 'force.f_d.times' must be strictly increasing",
        "times[1]=6, times[2]=6",
    )


def test_error_steps_negative_time():
    _expect(_with(STEPS_SRC, times=[-1.0, 3.0, 6.0]), "parameter 'force.f_d.times[0]' must be >= 0")


@pytest.mark.parametrize("smooth", [0.0, -1.0])
def test_error_steps_smooth_not_positive(smooth):
    _expect(_with(STEPS_SRC, smooth=smooth), "parameter 'force.f_d.smooth' must be > 0")


def test_error_steps_transitions_overlap():
    _expect(
        _with(STEPS_SRC, times=[0.0, 3.0, 4.0], smooth=1.5),
        "parameter 'force.f_d.times' must satisfy times[i+1] - times[i] >= 'force.f_d.smooth'",
        "times[2] - times[1] = 1 < smooth=1.5",
    )


def test_error_names_the_given_key():
    _expect(
        _with(RAMP_SRC, t1=1.0), "'profiles.press.t1' must be > 'profiles.press.t0'", key="profiles.press"
    )
    _expect({"type": "sin"}, "'profiles.press.type'", "did you mean 'sine'", key="profiles.press")
    _expect("abc", "parameter 'profiles.press'", key="profiles.press")


def test_direct_construction_is_validated():
    with pytest.raises(ScenarioError, match="RampForce.t1"):
        RampForce(0.0, 1.0, 5.0, 2.0)
    with pytest.raises(ScenarioError, match="StepsForce.values"):
        StepsForce((0.0, 1.0), (1.0,), 0.5)
    with pytest.raises(ScenarioError, match="SineForce.omega"):
        SineForce(1.0, 1.0, -1.0)
