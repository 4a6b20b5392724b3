"""The drones' sensors: what the controller is shown of the true state.

A sensor model corrupts the true position, velocity, Euler angles and Euler rates additively;
its corruption depends on time and a seeded generator only, so it is drawn in blocks of control
steps (``(chunk, 4, n, 3)``: ``[step][position, velocity, euler, euler rate][drone][axis]``) and
both backends add the same numbers (:func:`corrupt`). With noise, the measured rotation is the
one of the noisy angles; without, it is the true one. A new model is a :class:`SensorModel`
registered with :func:`sensor_model`, plus its schema entry.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from ppfc_mj.lawkit import law
from ppfc_mj.registry import Registry

__all__ = ["SensorModel", "GaussianNoise", "sensor_model", "sensor_kinds", "corrupt", "CHANNELS"]

CHANNELS = ("position", "velocity", "euler", "euler_rate")


@law
def corrupt(value, noise):
    """A measured value: ``true + corruption``."""
    return value + noise


class SensorModel(ABC):
    """Additive corruption of the four measured channels (see the module docstring)."""

    noisy: bool

    @classmethod
    @abstractmethod
    def from_config(cls, config: dict) -> SensorModel:
        """The model of the scenario's ``sensors`` block (a plain mapping)."""

    @abstractmethod
    def draw(self, rng: np.random.Generator, out: np.ndarray) -> None:
        """Fill ``out`` ``(chunk, 4, n, 3)`` with the corruption of the next ``chunk`` steps."""


SENSORS: Registry[SensorModel] = Registry("sensor model")


def sensor_model(kind: str) -> Callable[[type[SensorModel]], type[SensorModel]]:
    """Class decorator: register a sensor model under ``sensors.kind``."""
    return SENSORS.register(kind)


def sensor_kinds() -> dict[str, type[SensorModel]]:
    return SENSORS.entries()


@sensor_model("gaussian")
class GaussianNoise(SensorModel):
    """White Gaussian noise, one standard deviation per channel (m, m/s, rad, rad/s).

    The draws are ``0 + sigma z`` with ``z`` standard normals in the order
    ``[step][channel][drone][axis]``: the numbers ``rng.normal(0, sigma, (n, 3))`` gives, channel
    after channel, step after step.
    """

    def __init__(self, position: float, velocity: float, euler: float, euler_rate: float) -> None:
        self.sigma = np.array([position, velocity, euler, euler_rate], dtype=float)
        self.noisy = bool(np.any(self.sigma > 0))

    @classmethod
    def from_config(cls, config: dict) -> GaussianNoise:
        c = config
        return cls(c["position_noise"], c["velocity_noise"], c["attitude_noise"], c["rate_noise"])

    def draw(self, rng: np.random.Generator, out: np.ndarray) -> None:
        rng.standard_normal(out=out)
        out *= self.sigma[None, :, None, None]
