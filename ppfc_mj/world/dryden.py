"""Dryden turbulence: the MIL-HDBK-1797 / MIL-F-8785C low-altitude model, sampled exactly.

Scales (``h`` the altitude in feet, clipped below at :data:`H_MIN_FT`)::

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2                      (ft)
    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

with ``W20`` the wind speed at 20 ft (:data:`W20_KT`: light 15 kt, moderate 30 kt, severe 45 kt).
Spectra, as the transfer functions that shape unit white noise (``V`` the airspeed)::

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + L_u s / V)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v s / V) / (1 + L_v s / V)^2
    H_w(s) = the same with L_w, sigma_w

The one-sided PSD ``Phi(omega) = |H(j omega)|^2`` over ``omega`` in ``[0, inf)`` (rad/s)
integrates to ``sigma^2``: the shaping noise has the two-sided intensity ``pi``.

``H_v`` and ``H_w`` are MIL-F-8785C's, the form that goes with these scales. MIL-HDBK-1797 writes
the same filters as ``sigma sqrt(2 L / (pi V)) (1 + 2 sqrt(3) L s / V) / (1 + 2 L s / V)^2`` with
its own ``L_v = L_u / 2`` and ``L_w = h / 2``: the same spectrum. Mixing the two (the handbook's
``2 L`` with the specification's ``L``) would halve the variance: its PSD integrates to
``sigma^2 / 2``.

Sampling (:class:`DrydenField`): each filter as a state-space system driven by white noise,
discretized exactly with Van Loan's method (the matrix exponential gives the transition matrix
and the covariance of the noise accumulated over one step), started from the stationary
covariance. The sampled series is then a sample of the continuous process at the step times: its
variance is ``sigma^2`` at any step size, with no Euler error. The state matrices are lower
triangular (a first-order lag for ``u``, a chain of two equal lags for ``v`` and ``w``), so a block
of steps is a few first-order recursions, each one :func:`scipy.signal.lfilter` call along time
with its state carried from block to block.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import cholesky, solve_continuous_lyapunov
from scipy.signal import lfilter

__all__ = [
    "FT",
    "KNOT",
    "W20_KT",
    "H_MIN_FT",
    "H_MAX_FT",
    "low_altitude_scales",
    "psd",
    "state_space",
    "expm_small",
    "van_loan",
    "spatial_mixing",
    "DrydenField",
]

FT = 0.3048
"""m per foot."""
KNOT = 1852.0 / 3600.0
"""m/s per knot."""
W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
"""Wind speed at 20 ft by turbulence intensity (MIL-HDBK-1797, low altitude), kt."""
H_MIN_FT = 10.0
"""The low-altitude form holds for 10 ft <= h <= 1000 ft; below 10 ft ``L_w = h`` shrinks to
zero (the vertical gust would become white noise of vanishing scale) and so does ``L_u``: the
altitude is clipped to 10 ft there, as the handbook's tables and the usual implementations do."""
H_MAX_FT = 1000.0
"""Top of the low-altitude form (above it the handbook switches to the medium/high-altitude
model, not implemented)."""


def low_altitude_scales(
    altitude_m: float, intensity: str | None = None, sigma: Sequence[float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(sigma, length)``, ``(3,)`` each in m/s and m, for the components ``u, v, w``.

    Args:
        altitude_m: height above ground, m (clipped below at :data:`H_MIN_FT`).
        intensity: ``light``, ``moderate`` or ``severe`` (``sigma`` from ``W20``)...
        sigma: ...or the intensities themselves, m/s (exactly one of the two).
    """
    if (intensity is None) == (sigma is None):
        raise ValueError("give exactly one of intensity and sigma")
    h = max(float(altitude_m) / FT, H_MIN_FT)
    base = 0.177 + 0.000823 * h
    l_uv = h / base**1.2
    length = np.array([l_uv, l_uv, h]) * FT
    if sigma is None:
        sw = 0.1 * W20_KT[intensity] * KNOT
        suv = sw / base**0.4
        return np.array([suv, suv, sw]), length
    return np.asarray(sigma, dtype=float).reshape(3).copy(), length


def psd(component: int, omega: np.ndarray, sigma: float, length: float, airspeed: float):
    """The one-sided PSD ``|H(j omega)|^2`` of component ``0`` (u), ``1`` (v) or ``2`` (w),
    (m/s)^2 per rad/s, at ``omega`` rad/s."""
    x = length * np.asarray(omega, dtype=float) / airspeed
    if component == 0:
        return sigma**2 * 2.0 * length / (np.pi * airspeed) / (1.0 + x * x)
    return sigma**2 * length / (np.pi * airspeed) * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2


def state_space(
    component: int, sigma: float, length: float, airspeed: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of ``H`` driven by unit-intensity white noise (``B`` carries the
    ``sqrt(pi)`` of the one-sided convention); ``A`` lower triangular.

    ``u``: ``x' = -x / tau + sqrt(pi) xi``, ``y = K / tau x`` with ``tau = L/V``,
    ``K = sigma sqrt(2 L / (pi V))``. ``v, w``: ``H = K (1 + a s) / (b^2 (s - p)^2)`` with
    ``a = sqrt(3) L / V``, ``b = L / V``, ``p = -1/b``, ``K = sigma sqrt(L / (pi V))``; the
    states ``x1 = sqrt(pi) xi / (s - p)`` and ``x2 = x1 / (s - p)`` give
    ``y = K / b^2 (a x1 + (1 + a p) x2)``.
    """
    root_pi = np.sqrt(np.pi)
    if component == 0:
        tau = length / airspeed
        gain = sigma * np.sqrt(2.0 * length / (np.pi * airspeed))
        return np.array([[-1.0 / tau]]), np.array([[root_pi]]), np.array([[gain / tau]])
    a, b = np.sqrt(3.0) * length / airspeed, length / airspeed
    p = -1.0 / b
    gain = sigma * np.sqrt(length / (np.pi * airspeed)) / (b * b)
    return (
        np.array([[p, 0.0], [1.0, p]]),
        np.array([[root_pi], [0.0]]),
        np.array([[gain * a, gain * (1.0 + a * p)]]),
    )


def expm_small(m: np.ndarray) -> np.ndarray:
    """``exp(m)`` of a small matrix: scaling and squaring of a degree-18 Taylor series (the
    scaled matrix has norm <= 1/2: truncation error below 1e-23). Not ``scipy.linalg.expm``:
    its BLAS calls wake OpenBLAS's threads, which then spin for about 50 ms of CPU, right
    before the closed loop starts."""
    norm = float(np.abs(m).sum(axis=1).max())
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    x = m / 2.0**squarings
    term = out = np.eye(len(m))
    for k in range(1, 19):
        term = term @ x / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def van_loan(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization of ``x' = A x + B xi`` (``xi`` unit white noise) over ``dt``:
    ``(Ad, Qd)`` with ``x_{k+1} = Ad x_k + w_k``, ``cov(w_k) = Qd``.

    Van Loan (1978): ``expm([[-A, B B^T], [0, A^T]] dt) = [[., G12], [0, G22]]`` gives
    ``Ad = G22^T`` and ``Qd = Ad G12``.
    """
    s = a.shape[0]
    m = np.zeros((2 * s, 2 * s))
    m[:s, :s], m[:s, s:], m[s:, s:] = -a, b @ b.T, a.T
    g = expm_small(m * dt)
    ad = g[s:, s:].T
    qd = ad @ g[:s, s:]
    return ad, 0.5 * (qd + qd.T)


def spatial_mixing(positions: np.ndarray, length: float) -> np.ndarray:
    """``(n, n)`` lower-triangular ``M`` with ``M M^T = rho``, ``rho_ij = exp(-d_ij / L)``
    (``d_ij`` the distances between ``positions``), rows of unit norm: mixing independent unit
    processes with ``M`` gives processes of the same variance correlated by ``rho``.

    Drones at the same point make ``rho`` singular: a jitter of 1e-12, then tenfold more, is
    added to the diagonal until the factorization succeeds, and the rows are renormalized."""
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1))
    rho = np.exp(-d / length)
    jitter = 0.0
    while True:
        try:
            m = cholesky(rho + jitter * np.eye(len(p)), lower=True)
            break
        except np.linalg.LinAlgError:
            jitter = 1e-12 if jitter == 0.0 else 10.0 * jitter
    return m / np.sqrt((m * m).sum(axis=1, keepdims=True))


BLAS_FROM = 16
"""Points from which the spatial mixing is a BLAS product. Below, ``einsum``'s own loop: a BLAS
call wakes OpenBLAS's threads, whose spinning costs a small closed loop more than the product
(measured: +5 us a step at n = 4 on a loaded two-core machine); above, the O(n^2) product
dominates and BLAS is 8x faster (n = 1024)."""


def _mix(m: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``m @ y``, ``(n, n) @ (n, T)``."""
    if len(m) == 1:
        return m[0, 0] * y
    return m @ y if len(m) >= BLAS_FROM else np.einsum("ij,jt->it", m, y)


class _Component:
    """One Dryden component at ``n`` independent points: discretized system and state."""

    def __init__(self, component: int, sigma: float, length: float, airspeed: float, dt: float):
        a, b, c = state_space(component, sigma, length, airspeed)
        ad, qd = van_loan(a, b, dt)
        upper = np.triu(ad, 1)
        if np.abs(upper).max(initial=0.0) > 1e-12 * np.abs(ad).max():
            raise AssertionError("the Dryden transition matrix must be lower triangular")
        self.ad = np.tril(ad)
        self.noise = cholesky(qd, lower=True)  # w_k = noise @ z_k
        p = solve_continuous_lyapunov(a, -b @ b.T)  # stationary covariance of x
        self.start = cholesky(0.5 * (p + p.T), lower=True)
        self.c = c[0]
        self.states = a.shape[0]


class DrydenField:
    """Dryden turbulence ``(u, v, w)`` at ``n`` points, sampled every ``dt`` seconds.

    Every point has its own realisation of the three filters; the realisations are mixed by
    :func:`spatial_mixing` per component, so that points ``i`` and ``j`` are correlated by
    ``exp(-d_ij / L_c)`` (``L_c`` that component's scale, ``d_ij`` from ``positions``). Mixing
    the outputs of identical linear filters is mixing their white-noise inputs.

    :meth:`sample` is a function of the step index alone: the series is generated in chunks of
    :attr:`chunk` steps on a fixed grid (chunk ``j`` holds the steps ``j chunk ..``), its random
    numbers drawn in time order from one generator (seeded with ``seed``); a request that is
    neither in the current chunk nor in the next restarts from step 0. Long chunks keep the
    per-call overhead of the recursions small: the cost per step is that of its 5 random
    numbers per point (plus the O(n^2) mixing).

    Args:
        sigma, length: ``(3,)`` intensities (m/s) and scales (m) of ``u, v, w``.
        airspeed: ``V`` of the filters, m/s.
        dt: the step, s.
        positions: ``(n, 3)`` the points, m (the spatial correlation).
        seed: seed of the field's own generator (``np.random.default_rng(seed)``).
        axes: ``(3, 3)`` rows: the directions of ``u, v, w`` in the frame :meth:`sample` returns
            (default: the identity, ``u, v, w`` themselves).
    """

    def __init__(
        self,
        sigma: Sequence[float],
        length: Sequence[float],
        airspeed: float,
        dt: float,
        positions: np.ndarray,
        seed: int | Sequence[int],
        axes: np.ndarray | None = None,
    ) -> None:
        self.sigma = np.asarray(sigma, dtype=float).reshape(3)
        self.length = np.asarray(length, dtype=float).reshape(3)
        self.airspeed, self.dt, self.seed = float(airspeed), float(dt), seed
        self.positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        self.n = len(self.positions)
        self.parts = [
            _Component(k, self.sigma[k], self.length[k], self.airspeed, self.dt) for k in range(3)
        ]
        self.mixing = [spatial_mixing(self.positions, self.length[k]) for k in range(3)]
        self.channels = sum(c.states for c in self.parts)  # random numbers per point and step
        self.axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float).reshape(3, 3)
        self.chunk = int(np.clip(2**18 // max(self.n, 1), 256, 8192))
        self._buffer = np.empty((self.chunk, self.n, 3))
        self._reset()

    def _reset(self) -> None:
        """Back to step 0: a fresh generator, the states drawn from the stationary law."""
        self.rng = np.random.default_rng(self.seed)
        z = self.rng.standard_normal((self.n, self.channels))
        self.state, col = [], 0
        for c in self.parts:  # x_0 ~ N(0, P)
            self.state.append(np.einsum("ib,ab->ia", z[:, col : col + c.states], c.start))
            col += c.states
        self._held = -1  # the chunk in the buffer (none yet)

    def sample(self, start: int, count: int, out: np.ndarray | None = None) -> np.ndarray:
        """``(count, n, 3)``: ``u, v, w`` at the steps ``start .. start + count - 1``, m/s."""
        if out is None:
            out = np.empty((count, self.n, 3))
        done = 0
        while done < count:
            k = start + done
            j = k // self.chunk
            if j != self._held:
                if j != self._held + 1:
                    self._reset()
                    while self._held + 1 < j:
                        self._advance(None)
                self._advance(self._buffer)
            a = k - j * self.chunk
            take = min(count - done, self.chunk - a)
            out[done : done + take] = self._buffer[a : a + take]
            done += take
        return out

    def _advance(self, out: np.ndarray | None) -> None:
        """The next chunk (into ``out`` when given); the states move on.

        The random numbers are drawn time-major (the stream does not depend on the chunking)
        and filtered point-major, ``(n, chunk)`` contiguous rows."""
        z = self.rng.standard_normal((self.chunk, self.n, self.channels))
        z = np.ascontiguousarray(z.transpose(2, 1, 0))  # (channels, n, chunk)
        col, mixed = 0, []
        for k, c in enumerate(self.parts):
            x0, xs = self.state[k], []  # xs: the states at the chunk's steps, (n, chunk) each
            for a in range(c.states):
                # x_a[k+1] = d x_a[k] + sum_{b<a} Ad[a,b] x_b[k] + w_a[k], w = chol(Qd) z
                drive = c.noise[a, 0] * z[col]
                for b in range(1, a + 1):
                    drive += c.noise[a, b] * z[col + b]
                for b in range(a):
                    drive += c.ad[a, b] * xs[b]
                d = c.ad[a, a]
                nxt, _ = lfilter([1.0], [1.0, -d], drive, axis=-1, zi=d * x0[:, a : a + 1])
                x = np.empty_like(nxt)
                x[:, 0], x[:, 1:] = x0[:, a], nxt[:, :-1]
                xs.append(x)
                x0[:, a] = nxt[:, -1]
            col += c.states
            if out is not None:
                y = c.c[0] * xs[0]
                for a in range(1, c.states):
                    y += c.c[a] * xs[a]
                mixed.append(_mix(self.mixing[k], y))
        if out is not None:  # (chunk, n, 3) in the frame of axes
            for d in range(3):
                out[:, :, d] = (
                    self.axes[0, d] * mixed[0]
                    + self.axes[1, d] * mixed[1]
                    + self.axes[2, d] * mixed[2]
                ).T
        self._held += 1
