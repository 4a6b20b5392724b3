"""RBF network (ppfc_mj.control.rbf): basis, output and the adaptive law's fixed point.

``Phi_j(Z) = exp(-|Z - c_j|^2 / b^2)`` with ``c_j = (z_j, z_j, z_j)``; output
``W^T Phi / scale``; ``W_dot = gamma Phi (g / scale)^T - Gamma W``. For constant ``Z`` and ``g``
the law is linear and stable: ``W(t) = W* (1 - exp(-Gamma t))`` from ``W(0) = 0`` with
``W* = gamma Phi g^T / (scale Gamma)`` (solve ``W_dot = 0``).
"""

from __future__ import annotations

import numpy as np
import pytest

from ppfc_mj.control.laws.network import RBFNetwork


def test_basis_shape_and_values() -> None:
    net = RBFNetwork(n_drones=3, n_nodes=7, span=1.5, width=0.8)
    np.testing.assert_allclose(net.centres, np.linspace(-1.5, 1.5, 7), rtol=1e-15)
    z = np.array([[net.centres[2]] * 3, [net.centres[6]] * 3, [100.0, -100.0, 100.0]])
    phi = net.basis(z)
    assert phi.shape == (3, 7)
    # At a centre: that node is 1 and the others follow the Gaussian of the 3-D distance.
    assert phi[0, 2] == pytest.approx(1.0, abs=1e-15)
    assert phi[1, 6] == pytest.approx(1.0, abs=1e-15)
    expected = np.exp(-3.0 * (net.centres - net.centres[2]) ** 2 / 0.8**2)
    np.testing.assert_allclose(phi[0], expected, rtol=1e-14)
    assert np.argmax(phi[0]) == 2 and np.argmax(phi[1]) == 6
    # Far from every centre: nothing.
    assert np.all(phi[2] < 1e-300)
    assert np.all((phi >= 0) & (phi <= 1))


def test_basis_matches_explicit_loop() -> None:
    rng = np.random.default_rng(31)
    net = RBFNetwork(n_drones=5, n_nodes=9, span=2.0, width=1.3)
    z = rng.normal(0.0, 1.5, (5, 3))
    phi = net.basis(z)
    for i in range(5):
        for j, c in enumerate(net.centres):
            d2 = np.sum((z[i] - np.array([c, c, c])) ** 2)
            assert phi[i, j] == pytest.approx(np.exp(-d2 / 1.3**2), rel=1e-13)


def test_output_is_weights_times_basis_over_scale() -> None:
    rng = np.random.default_rng(32)
    net = RBFNetwork(n_drones=4, n_nodes=6, scale=250.0)
    net.weights[:] = rng.normal(size=net.weights.shape)
    z = rng.normal(size=(4, 3))
    out = net.evaluate(z)
    phi = net.basis(z)
    for i in range(4):
        np.testing.assert_allclose(out[i], net.weights[i].T @ phi[i] / 250.0, rtol=1e-13)
    np.testing.assert_allclose(net.phi, phi, rtol=1e-15)


def test_weight_rate_formula() -> None:
    rng = np.random.default_rng(33)
    net = RBFNetwork(n_drones=2, n_nodes=5, scale=10.0, gamma=3.0, leakage=0.5)
    net.weights[:] = rng.normal(size=net.weights.shape)
    net.evaluate(rng.normal(size=(2, 3)))
    g = rng.normal(size=(2, 3))
    expected = 3.0 * net.phi[:, :, None] * g[:, None, :] / 10.0 - 0.5 * net.weights
    np.testing.assert_allclose(net.weight_rate(g), expected, rtol=1e-14)


@pytest.mark.parametrize(("gamma", "leakage", "scale"), [(1.0, 2.0, 250.0), (5.0, 0.5, 3.0)])
def test_weights_converge_to_the_fixed_point(gamma: float, leakage: float, scale: float) -> None:
    rng = np.random.default_rng(34)
    n = 3
    net = RBFNetwork(
        n_drones=n, n_nodes=9, span=2.0, width=1.0, scale=scale, gamma=gamma, leakage=leakage
    )
    z = rng.uniform(-1.0, 1.0, (n, 3))
    g = rng.normal(0.0, 2.0, (n, 3))
    phi = net.basis(z)
    w_star = gamma * phi[:, :, None] * g[:, None, :] / (scale * leakage)
    dt = 4e-3
    t_one = 1.0 / leakage
    steps_one = int(round(t_one / dt))
    t_end = 25.0 / leakage
    for k in range(int(round(t_end / dt))):
        net.evaluate(z)
        net.update(g, dt)
        if k + 1 == steps_one:  # one time constant: 1 - exp(-1) of the way
            # (explicit Euler: (1 - Gamma dt)^k instead of exp(-Gamma t), about Gamma dt off)
            np.testing.assert_allclose(net.weights, w_star * (1 - np.exp(-1.0)), rtol=leakage * dt)
    np.testing.assert_allclose(net.weights, w_star, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(net.weight_rate(g), 0.0, atol=1e-9 * np.abs(w_star).max())
    # The learned output is gamma |Phi|^2 g / (scale^2 Gamma).
    expected_out = gamma * np.sum(phi**2, axis=1)[:, None] * g / (scale**2 * leakage)
    np.testing.assert_allclose(net.evaluate(z), expected_out, rtol=1e-8)


def test_disabled_network_outputs_zero_and_does_not_learn() -> None:
    rng = np.random.default_rng(35)
    net = RBFNetwork(n_drones=2, enabled=False)
    z = rng.normal(size=(2, 3))
    for _ in range(50):
        np.testing.assert_array_equal(net.evaluate(z), 0.0)
        net.update(rng.normal(size=(2, 3)) * 100.0, 1e-2)
    np.testing.assert_array_equal(net.weights, 0.0)
    np.testing.assert_array_equal(net.evaluate(z), 0.0)


def test_enabled_network_does_learn() -> None:
    """The counterpart of the disabled case: the same inputs move the weights and the output."""
    rng = np.random.default_rng(35)
    net = RBFNetwork(n_drones=2, enabled=True)
    z = rng.normal(size=(2, 3)) * 0.5
    net.evaluate(z)
    net.update(np.ones((2, 3)), 1e-2)
    assert np.all(net.weights > 0)
    assert np.all(net.evaluate(z) > 0)


@pytest.mark.parametrize("leak_dt", [0.002, 0.5, 1.5, 3.0])
def test_weights_follow_the_closed_form_for_a_held_signal(leak_dt: float) -> None:
    """For a held input the adaptive law ``W_dot = gamma Phi g / L - Gamma W`` has the solution
    ``W(t) = W_inf (1 - exp(-Gamma t))``; the update is exact at every step, for every
    ``Gamma dt`` (explicit Euler oscillates beyond 1 and diverges beyond 2)."""
    dt = 1e-3
    leakage = leak_dt / dt
    net = RBFNetwork(1, n_nodes=3, span=1.0, width=1.0, scale=2.0, gamma=4.0, leakage=leakage)
    z = np.array([[0.2, -0.1, 0.4]])
    signal = np.array([[0.5, -1.0, 2.0]])
    net.evaluate(z)
    w_inf = 4.0 * net.phi[:, :, None] * (signal / 2.0)[:, None, :] / leakage
    for k in range(1, 40):
        net.update(signal, dt)
        expected = w_inf * (1.0 - np.exp(-leakage * k * dt))
        np.testing.assert_allclose(net.weights, expected, rtol=1e-10, atol=1e-15)
