"""Radial-basis-function network with the paper's adaptive law.

Network output (paper: ``L^-1 W_hat^T Phi(Z)``), per drone, 3 outputs::

    Phi_j(Z) = exp(-|Z - c_j|^2 / width^2),    out = W^T Phi(Z) / scale

Adaptive law (paper: ``W_hat_dot = S^T r L^-1 Phi(Z) - Gamma W_hat``)::

    W_dot = gamma * Phi(Z) (g / scale)^T - Gamma W

with ``g = r * S`` for the position network and ``g = S_a`` for the attitude network.

The paper gives neither the inputs ``Z`` nor the centres or widths. Here the centres lie on the
diagonal of the input cube: ``c_j = (z_j, z_j, z_j)`` with ``z_j`` evenly spaced on
``[-span, span]`` (``n_nodes`` of them), and the caller chooses ``Z`` (the PPF controller uses
the velocity for the position network and the Euler rates for the attitude network). The sum
over the nodes is taken node by node, in order, on both backends.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law, where

__all__ = ["rbf_basis", "held_step", "rbf_weight_step", "RBFNetwork"]


@law
def rbf_basis(z0, z1, z2, centre, width):
    """``Phi_j = exp(-|Z - c_j|^2 / b^2)`` for ``Z = (z0, z1, z2)``, ``c_j = centre (1, 1, 1)``."""
    d0, d1, d2 = z0 - centre, z1 - centre, z2 - centre
    return np.exp(-(d0 * d0 + d1 * d1 + d2 * d2) / (width * width))


@law
def held_step(rate, dt):
    """Step length that integrates ``x_dot = u - rate x`` exactly over ``dt`` for a held ``u``:
    ``(1 - exp(-rate dt)) / rate`` (``dt`` for ``rate = 0``)."""
    moving = rate * dt > 1e-12
    return where(moving, -np.expm1(-rate * dt) / where(moving, rate, 1.0), dt)


@law
def rbf_weight_step(weight, phi, signal, gamma, scale, leakage, step):
    """Paper's adaptive law over one control period, exact for the held ``Phi`` and ``g``:
    ``W += h (gamma Phi (g / L) - Gamma W)`` with ``h = held_step(Gamma, dt)``, i.e.
    ``W -> exp(-Gamma dt) W + h gamma Phi g / L``; stable for every ``Gamma dt``."""
    return weight + step * (gamma * phi * (signal / scale) - leakage * weight)


class RBFNetwork:
    """``n`` independent RBF networks (one per drone), 3 inputs and 3 outputs each.

    Args:
        n_drones: number of drones.
        n_nodes: Gaussian nodes per network.
        span: centres cover ``[-span, span]`` on each input axis.
        width: Gaussian width ``b`` (same units as ``Z``).
        scale: the paper's ``L`` for the network (250); output and learning signal are divided
            by it.
        gamma: adaptation gain ``gamma``.
        leakage: sigma-modification ``Gamma``.
        enabled: ``False`` gives zero output and no learning (ablation).
    """

    def __init__(
        self,
        n_drones: int,
        n_nodes: int = 9,
        span: float = 2.0,
        width: float = 1.0,
        scale: float = 250.0,
        gamma: float = 1.0,
        leakage: float = 2.0,
        enabled: bool = True,
    ) -> None:
        self.centres = np.linspace(-span, span, n_nodes)  # (J,), on every input axis
        self.width = float(width)
        self.scale = float(scale)
        self.gamma = float(gamma)
        self.leakage = float(leakage)
        self.enabled = enabled
        self.weights = np.zeros((n_drones, n_nodes, 3))  # W_hat, (n, J, 3)
        self.phi = np.zeros((n_drones, n_nodes))
        self.output = np.zeros((n_drones, 3))

    def basis(self, z: np.ndarray) -> np.ndarray:
        """``Phi(Z)`` for ``Z`` of shape ``(n, 3)`` -> ``(n, J)``."""
        return rbf_basis(z[:, 0:1], z[:, 1:2], z[:, 2:3], self.centres, self.width)

    def evaluate(self, z: np.ndarray) -> np.ndarray:
        """Network output ``W^T Phi(Z) / scale`` (``(n, 3)``); zeros when disabled."""
        if self.enabled:
            self.phi = self.basis(z)
            acc = self.phi[:, 0:1] * self.weights[:, 0]
            for j in range(1, self.phi.shape[1]):
                acc = acc + self.phi[:, j : j + 1] * self.weights[:, j]
            self.output = acc / self.scale
        return self.output

    def weight_rate(self, signal: np.ndarray) -> np.ndarray:
        """``W_dot = gamma Phi (signal / scale)^T - Gamma W`` with the last evaluated ``Phi``."""
        return (
            self.gamma * self.phi[:, :, None] * (signal / self.scale)[:, None, :]
            - self.leakage * self.weights
        )

    def update(self, signal: np.ndarray, dt: float) -> None:
        """Advance the weights by ``dt`` with the learning signal ``(n, 3)`` held over it."""
        if self.enabled:
            self.weights = rbf_weight_step(
                self.weights, self.phi[:, :, None], signal[:, None, :], self.gamma, self.scale,
                self.leakage, held_step(self.leakage, dt),
            )  # fmt: skip
