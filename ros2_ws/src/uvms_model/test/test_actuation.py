"""The true plant's actuators (derivation note D30): a command the thrusters and joints can give passes
bit for bit; beyond their limits only the achievable part acts, and the plant counts the steps."""

import numpy as np

from uvms_model.actuation import Actuation
from uvms_model.model_params import load_model_params
from uvms_model.thrusters import ThrusterAllocation


def test_a_command_inside_the_limits_passes_unchanged_and_one_beyond_is_cut_to_what_exists():
    params = load_model_params()
    act = Actuation(params)
    tau = np.array([10.0, -5.0, 8.0, 0.5, -0.3, 0.2, 1.0, -2.0, 0.5, 0.01])
    out, saturated = act(tau)
    assert not saturated and out.tobytes() == tau.tobytes()
    strong = tau.copy()
    strong[0] = 1000.0  # no thrust allocation within the T200 limits gives 1 kN of surge
    strong[7] = 30.0  # beyond the joint's 9 N m
    out, saturated = act(strong)
    assert saturated and out[0] < 400.0 and out[7] == 9.0
    u, wrench, _ = ThrusterAllocation(params).allocate(strong[:6])
    assert np.allclose(out[:6], wrench) and np.all(u <= params.thrusters.f_max + 1e-9)
    assert np.all(u >= params.thrusters.f_min - 1e-9)


def test_the_plant_applies_the_actuated_command():
    from uvms_model.model import UVMSModel
    from uvms_model.plant import Plant

    params = load_model_params()
    model = UVMSModel(params)
    strong = np.zeros(10)
    strong[0] = 1000.0
    a = Plant(model, actuation=Actuation(params))
    b = Plant(model)
    for _ in range(10):
        a.step(strong)
        b.step(strong)
    assert a.saturated_steps == 10 and b.saturated_steps == 0
    assert a.zeta[0] < 0.5 * b.zeta[0]  # the saturated surge force accelerates the vehicle less
