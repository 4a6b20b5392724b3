"""Yaw references, vectorized over time, with analytic derivatives."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.reference.base import yaw_kind

__all__ = ["SineYaw", "ConstantYaw"]


@yaw_kind("sine")
@dataclass(frozen=True)
class SineYaw:
    """Paper: ``psi_d = amplitude sin(frequency t + phase) + offset``."""

    amplitude: float = 1.0
    frequency: float = 1.0  # rad/s
    phase: float = 0.0
    offset: float = 0.0

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, w = self.amplitude, self.frequency
        th = w * t + self.phase
        s = np.sin(th)
        return a * s + self.offset, a * w * np.cos(th), -a * w * w * s


@yaw_kind("constant")
@dataclass(frozen=True)
class ConstantYaw:
    value: float = 0.0  # rad

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.full_like(t, self.value), np.zeros_like(t), np.zeros_like(t)
