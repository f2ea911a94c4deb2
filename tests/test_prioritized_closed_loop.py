"""Closed loop (headless): the wrist chatter of the paper's single velocity row is gone with the
prioritized rows (dynamic.row_set: prioritized, derivation note D27)."""

import numpy as np

from uvms_headless.loop import run_headless
from uvms_scenario.scenario import load_scenario


def _scenario(**overrides):
    return load_scenario("paper").with_overrides({"controller": "paper", **overrides})


def test_the_wrist_chatter_of_the_paper_velocity_row_is_gone_with_the_prioritized_rows():
    """0.2 m/s current with delta_bar derived from it (20 % model error): the paper's one velocity row
    dumps its deficit on the wrist roll (xi_9 > 1 within 3 s); the sampled-data rows keep every xi < 1."""
    over = {
        "dynamic.delta_bar": None,
        "dynamic.disturbance.current_max": "auto",
        "dynamic.disturbance.model_error": 0.2,
        "design.allow_outside": True,  # beyond paper.yaml's design current (the paper profile's study)
        "current.amplitude": [0.2, 0.2, 0.2],
        "current.omega": 0.3,
    }
    xi = {}
    for row_set in ("paper", "prioritized"):
        ts = run_headless(_scenario(**over, **{"dynamic.row_set": row_set}), duration=3.0)
        xi[row_set] = np.nanmax(np.abs(ts.xi), axis=0)
        assert np.all(ts.qp_ok)
    assert xi["paper"][9] > 1.0
    assert np.max(xi["prioritized"]) < 1.0
