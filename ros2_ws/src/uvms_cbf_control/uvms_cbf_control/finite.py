"""Input checks of the controller layers."""

from __future__ import annotations

import math

import numpy as np


def all_finite(*arrays) -> bool:
    """True if every entry of every array-like is finite, as np.isfinite(a).all() for each (math.isfinite
    over the floats: for the few small vectors of one control period cheaper than numpy's reduction)."""
    return all(all(map(math.isfinite, np.asarray(a, float).ravel().tolist())) for a in arrays)
