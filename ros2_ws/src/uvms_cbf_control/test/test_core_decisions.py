"""The core decides freshness and fallbacks from explicit arguments and says so in a typed status."""

import numpy as np
import pytest

from uvms_cbf_control.core import ControllerCore, Switches
from uvms_cbf_control.status import ControlStatus, DegradedMode, Uncertified
from uvms_model.sensor import true_wrench_in_sensor
from uvms_scenario.assembly import assemble, build_plant
from uvms_scenario.scenario import load_scenario


@pytest.fixture(scope="module")
def setup():
    asm = assemble(load_scenario("paper"))
    plant = build_plant(asm)
    w = true_wrench_in_sensor(asm.model_true, asm.contact, plant.q, plant.lambda_I)
    return asm, plant.q.copy(), plant.zeta.copy(), w


def test_status_values_equal_the_message_constants():
    from uvms_msgs.msg import ControllerStatus, KinematicStatus

    for msg in (KinematicStatus, ControllerStatus):
        consts = {
            name[len("STATUS_") :]: getattr(msg, name) for name in dir(msg) if name.startswith("STATUS_")
        }
        assert consts == {s.name: int(s) for s in ControlStatus}, msg.__name__


def test_degraded_mode_values_equal_the_message_constants():
    from uvms_msgs.msg import ControllerStatus

    pre = "DEGRADED_"
    consts = {n[len(pre) :]: getattr(ControllerStatus, n) for n in dir(ControllerStatus) if n.startswith(pre)}
    assert consts == {m.name: int(m) for m in DegradedMode}


def test_uncertified_flags_equal_the_message_constants():
    from uvms_msgs.msg import ControllerStatus, KinematicStatus

    pre = "UNCERTIFIED_"
    for msg in (KinematicStatus, ControllerStatus):
        consts = {n[len(pre) :]: getattr(msg, n) for n in dir(msg) if n.startswith(pre)}
        assert consts == {f.name: int(f) for f in Uncertified}, msg.__name__


def test_fresh_inputs_ok(setup):
    asm, q, z, w = setup
    core = ControllerCore(asm)
    kin = core.kinematic_step(0.0, q, z, w, state_age_s=0.05)
    res = core.torque_step(0.0, q, z, w, kin.zeta_r, kin.zeta_r_dot, state_age_s=0.05, reference_age_s=0.1)
    assert kin.status is ControlStatus.OK and res.status is ControlStatus.OK and res.ok


def test_stale_state_holds_previous_outputs(setup):
    asm, q, z, w = setup
    core = ControllerCore(asm, stale_timeout_s=0.1)
    kin = core.kinematic_step(0.0, q, z, w)
    res = core.torque_step(0.0, q, z, w, kin.zeta_r, kin.zeta_r_dot)
    q2 = q.copy()
    q2[0] += 0.01  # a different state must not be used when stale
    kin2 = core.kinematic_step(0.01, q2, z, w, state_age_s=0.1001)
    res2 = core.torque_step(0.01, q2, z, w, kin.zeta_r, kin.zeta_r_dot, state_age_s=0.1001)
    assert kin2.status is ControlStatus.STALE_STATE and not kin2.ok
    assert np.array_equal(kin2.zeta_r, kin.zeta_r) and not np.any(kin2.zeta_r_dot)
    assert res2.status is ControlStatus.STALE_STATE and not res2.ok
    assert np.array_equal(res2.tau, res.tau)
    # on the threshold the input is still fresh
    assert core.kinematic_step(0.02, q2, z, w, state_age_s=0.1).status is ControlStatus.OK


def test_stale_reference_tracks_zero(setup):
    asm, q, z, w = setup
    core_a, core_b = ControllerCore(asm), ControllerCore(asm)
    kin = core_a.kinematic_step(0.0, q, z, w)
    limit = 0.1 + 1.0 / asm.scenario.rates.kinematic_hz
    res_a = core_a.torque_step(0.0, q, z, w, kin.zeta_r, kin.zeta_r_dot, reference_age_s=limit + 1e-6)
    res_b = core_b.torque_step(0.0, q, z, w, np.zeros(10), np.zeros(10), reference_age_s=0.0)
    assert res_a.status is ControlStatus.STALE_REFERENCE and res_a.ok
    assert np.array_equal(res_a.tau, res_b.tau)  # exactly the zeta_r = 0 command
    assert np.any(kin.zeta_r != 0)  # and that differs from tracking the stale one


def test_nonfinite_input_is_flagged(setup):
    asm, q, z, w = setup
    core = ControllerCore(asm)
    bad = w.copy()
    bad[0] = np.nan
    assert core.kinematic_step(0.0, q, z, bad).status is ControlStatus.NONFINITE_INPUT
    res = core.torque_step(0.0, q, z, bad, np.zeros(10), np.zeros(10))
    assert res.status is ControlStatus.NONFINITE_INPUT and np.all(np.isfinite(res.tau))


def test_switches_are_typed():
    assert Switches.of({"velocity_cbf": False}).velocity_cbf is False
    with pytest.raises(ValueError, match="unknown switch"):
        Switches.of({"velocity": False})
