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
    _sigma: np.ndarray = field(init=False, repr=False, compare=False)  # sigma, computed once

    def __post_init__(self):
        if self.noise_ratio < 0.0 or self.force_scale <= 0.0 or self.lever <= 0.0:
            raise ValueError("FTSensor: need noise_ratio >= 0, force_scale > 0, lever > 0")
        b = np.asarray(self.bias, dtype=float)
        if b.shape != (6,):
            raise ValueError(f"FTSensor.bias must have shape (6,), got {b.shape}")
        object.__setattr__(self, "bias", b)
        s_f = self.noise_ratio * self.force_scale
        sigma = np.array([s_f, s_f, s_f, s_f * self.lever, s_f * self.lever, s_f * self.lever])
        sigma.setflags(write=False)
        object.__setattr__(self, "_sigma", sigma)

    @property
    def sigma(self) -> np.ndarray:
        return self._sigma.copy()

    def measure(self, wrench_S, rng: np.random.Generator) -> np.ndarray:
        """Noisy wrench in {S}: wrench_S + bias + N(0, sigma^2). Pure given rng state."""
        return np.asarray(wrench_S, dtype=float) + self.bias + self._sigma * rng.standard_normal(6)


def true_wrench_in_sensor(model, contact, q, lambda_I) -> np.ndarray:
    """The TRUE contact wrench lambda_I (about the tool tip, in {I}) as the F/T sensor sees it:
    [N; N m] about the sensor origin, in {S} (contact.ContactModel.wrench_in_sensor at the model's
    tool and sensor poses for configuration q). The one place the noise-free sensor reading is made."""
    p_e_I, _, p_S_I, R_IS = model.tool_and_sensor_pose(q)
    return contact.wrench_in_sensor(lambda_I, p_e_I, R_IS, p_S_I)


class NoisyFTSensor:
    """The simulated F/T sensor of a run: FTSensor noise (std = noise_ratio * force_scale on forces,
    times the lever on torques) plus an optional absolute std noise_abs, from one seeded generator.

    __call__(wrench_S) -> measured wrench_S (6,) [N; N m] in {S}; the sequence depends only on the seed
    and the number of calls (the simulator and the headless loop sample it identically).
    """

    def __init__(self, noise_ratio: float, noise_abs: float, seed: int, force_scale: float = 1.0, bias=None):
        self.sensor = FTSensor(
            noise_ratio=float(noise_ratio),
            force_scale=float(force_scale),
            bias=np.zeros(6) if bias is None else np.asarray(bias, dtype=float),
        )
        self.noise_abs = float(noise_abs)
        self.rng = np.random.default_rng(seed)

    def __call__(self, wrench_S) -> np.ndarray:
        w = self.sensor.measure(wrench_S, self.rng)
        if self.noise_abs > 0:
            w = w + self.noise_abs * self.rng.standard_normal(6)
        return w
