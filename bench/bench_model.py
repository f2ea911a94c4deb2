"""Micro-benchmarks of the uvms_model hot path (not a test).

Run:  cd /work/main && PYTHONPATH=ros2_ws/src/uvms_model python bench/bench_model.py
Prints median / p99 microseconds per call and the headless plant real-time factor at a 1 kHz step
(paper scenario: contact with the wall, paper sea current, zero-order-hold tau). run() returns a dict.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

_HERE = os.path.dirname(os.path.abspath(__file__))
_PKG = os.path.join(_HERE, "..", "ros2_ws", "src", "uvms_model")
if _PKG not in sys.path:
    sys.path.insert(0, _PKG)

from uvms_model.contact import ContactModel  # noqa: E402
from uvms_model.current import paper_current  # noqa: E402
from uvms_model.initial import solve_initial_contact  # noqa: E402
from uvms_model.model import UVMSModel  # noqa: E402
from uvms_model.model_params import load_model_params  # noqa: E402
from uvms_model.plant import Plant  # noqa: E402


def _time(fn, n=2000, warm=200):
    for _ in range(warm):
        fn()
    ts = np.empty(n)
    pc = time.perf_counter
    for i in range(n):
        t0 = pc()
        fn()
        ts[i] = pc() - t0
    ts *= 1e6
    return float(np.median(ts)), float(np.percentile(ts, 99))


def run(sim_seconds: float = 10.0, method: str = "euler_si", verbose: bool = True) -> dict:
    params = load_model_params()
    model = UVMSModel(params)
    contact = ContactModel([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], law="quadratic", k=300.0)
    q0 = solve_initial_contact(model, contact, 0.45, np.eye(3), None)
    rng = np.random.default_rng(0)
    zeta = rng.normal(scale=0.05, size=10)
    vc = paper_current(3.0)
    tau = model.restoring_forces(q0)
    lam = contact.wrench_I(model.forward_kinematics(q0)[0])
    res = {}
    for name, fn in [
        ("mass_matrix", lambda: model.mass_matrix(q0)),
        ("bias_rigid", lambda: model.bias_rigid(q0, zeta)),
        ("restoring", lambda: model.restoring_forces(q0)),
        ("jacobian", lambda: model.jacobian(q0)),
        ("forward_kinematics", lambda: model.forward_kinematics(q0)),
        ("terms", lambda: model.terms(q0, zeta, vc)),
        ("forward_dynamics", lambda: model.forward_dynamics(q0, zeta, tau, lam, vc)),
    ]:
        med, p99 = _time(fn)
        res[f"{name}_us_median"] = med
        res[f"{name}_us_p99"] = p99
    pl = Plant(model, contact=contact, current=paper_current, dt=1e-3, q0=q0, method=method)
    med, p99 = _time(lambda: pl.step(tau), n=2000)
    res["plant_step_us_median"] = med
    res["plant_step_us_p99"] = p99
    pl = Plant(model, contact=contact, current=paper_current, dt=1e-3, q0=q0, method=method)
    n = int(round(sim_seconds / 1e-3))
    t0 = time.perf_counter()
    for _ in range(n):
        pl.step(tau)
    wall = time.perf_counter() - t0
    res["plant_rtf_headless"] = sim_seconds / wall
    res["plant_method"] = method
    res["plant_sim_seconds"] = sim_seconds
    res["final_force_N"] = pl.f
    if verbose:
        for k, v in res.items():
            print(f"{k:32s} {v:.2f}" if isinstance(v, float) else f"{k:32s} {v}")
    return res


if __name__ == "__main__":
    meth = sys.argv[1] if len(sys.argv) > 1 else "euler_si"
    run(method=meth)
