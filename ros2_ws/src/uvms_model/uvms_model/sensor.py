"""Force/torque sensor model: Gaussian noise (paper: 5 % standard deviation) and optional constant bias."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class FTSensor:
    """Noise std: force noise_ratio * force_scale (N), torque noise_ratio * force_scale * lever (N m).

    force_scale default 1.0 N (= the paper's desired force f_d), lever default 0.12 m (tool length, sensor
    to tip); bias (6,) constant added to every measurement.
    """
    noise_ratio: float = 0.05
    force_scale: float = 1.0
    lever: float = 0.12
    bias: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self):
        if self.noise_ratio < 0.0 or self.force_scale <= 0.0 or self.lever <= 0.0:
            raise ValueError('FTSensor: need noise_ratio >= 0, force_scale > 0, lever > 0')
        b = np.asarray(self.bias, dtype=float)
        if b.shape != (6,):
            raise ValueError(f'FTSensor.bias must have shape (6,), got {b.shape}')
        object.__setattr__(self, 'bias', b)

    @property
    def sigma(self) -> np.ndarray:
        s_f = self.noise_ratio * self.force_scale
        return np.array([s_f, s_f, s_f, s_f * self.lever, s_f * self.lever, s_f * self.lever])

    def measure(self, wrench_S, rng: np.random.Generator) -> np.ndarray:
        """Noisy wrench in {S}: wrench_S + bias + N(0, sigma^2). Pure given rng state."""
        return np.asarray(wrench_S, dtype=float) + self.bias + self.sigma * rng.standard_normal(6)
