"""Shared helpers for uvms_model tests."""

import numpy as np


def random_config(rng, model=None):
    q = np.zeros(11)
    q[:3] = rng.uniform(-2.0, 2.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(-np.pi, np.pi, 4)
    return q


def random_velocity(rng, scale=0.5):
    return rng.normal(scale=scale, size=10)
