"""Sea-current models: callables t (s) -> v_current_I (3,) m/s in {I} (docs/core-api.md)."""

from __future__ import annotations

import math

import numpy as np


def paper_current(t: float) -> np.ndarray:
    """Paper scenario (paper Section IV): 0.1 sin(pi t / 25) m/s along x, y and z of {I}."""
    s = 0.1 * math.sin(math.pi * t / 25.0)
    return np.array([s, s, s])


class ConstantCurrent:
    """Constant current v_I (3,) m/s in {I}."""

    def __init__(self, v_I):
        self.v_I = np.asarray(v_I, dtype=float).reshape(3).copy()

    def __call__(self, t: float) -> np.ndarray:
        return self.v_I.copy()


class SinusoidalCurrent:
    """v_current_I(t) = amplitude sin(omega t), amplitude (3,) m/s per {I} axis, omega rad/s."""

    def __init__(self, amplitude, omega: float):
        self.amplitude = np.asarray(amplitude, dtype=float).reshape(3).copy()
        self.omega = float(omega)

    def __call__(self, t: float) -> np.ndarray:
        return self.amplitude * math.sin(self.omega * t)


class FunctionCurrent:
    """Wraps fn(t) -> array-like (3,) m/s in {I}; validates the shape."""

    def __init__(self, fn):
        if not callable(fn):
            raise TypeError("FunctionCurrent needs a callable t -> (3,)")
        self.fn = fn

    def __call__(self, t: float) -> np.ndarray:
        v = np.asarray(self.fn(t), dtype=float)
        if v.shape != (3,):
            raise ValueError(f"current function must return shape (3,), got {v.shape}")
        return v


def no_current(t: float) -> np.ndarray:
    return np.zeros(3)
