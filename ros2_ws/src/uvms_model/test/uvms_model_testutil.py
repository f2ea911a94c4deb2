"""Shared helpers for uvms_model tests."""

import numpy as np


def random_config(rng, model=None, n_joints=4):
    """Base position in [-2, 2] m, a random attitude, n_joints joint angles in [-pi, pi]."""
    q = np.zeros(7 + n_joints)
    q[:3] = rng.uniform(-2.0, 2.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(-np.pi, np.pi, n_joints)
    return q


def random_velocity(rng, scale=0.5):
    return rng.normal(scale=scale, size=10)
