"""The safety filter's laws: a braking-distance barrier per pair and obstacle, its constraint row,
and the small QP that each drone solves every control step (``docs/safety_filter.md``).

Barrier (Wang, Ames and Egerstedt, "Safety barrier certificates for collisions-free multirobot
systems", IEEE T-RO 2017, with their double integrator): for a distance ``d`` to keep above
``D_s`` (a drone pair's centre distance, or a drone's distance to an obstacle's surface),
closing at ``d_dot``, with the braking acceleration ``A`` the two sides can spend::

    h = sqrt(2 A (d - D_s)) + d_dot

``h >= 0`` says: braking at ``A`` from now on stops the approach before ``d`` reaches ``D_s``.
With ``n`` the unit vector along the distance's gradient (``d_dot = n . v_rel``) and ``kappa``
the curvature term ``v_rel^T (grad^2 d) v_rel`` (for a pair ``(|v_rel|^2 - d_dot^2) / d``)::

    h_dot = n . a_rel + kappa + A d_dot / sqrt(2 A (d - D_s))

and the condition ``h_dot >= -gamma h^3`` is linear in the accelerations:
``-n . a_rel <= gamma h^3 + kappa + A d_dot / sqrt(2 A (d - D_s))``. A pair shares it:
drone ``i`` takes ``alpha_i / A`` of the bound (``A = alpha_i + alpha_j``) and constrains its
own acceleration only (decentralised, Wang et al. Sec. IV); an obstacle does not move, so
``A = alpha_i`` and the drone takes it all. ``d - D_s`` is floored at ``floor`` (m), where the
square root's derivative would be infinite.

The QP of drone ``i`` is ``min |a - a_nom|^2`` subject to ``g_r . a <= b_r`` for every row:
:func:`qp_project`, the dual active-set method of Goldfarb and Idnani (Math. Programming 27,
1983) for the identity Hessian (a projection onto a polyhedron in R^3): exact after finitely
many steps, and it reports an infeasible set of rows. Every function here runs on numpy scalars
and arrays (one drone per call) and compiles unchanged (``ppfc_mj.lawkit``).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import compiled_part, law

__all__ = [
    "braking_barrier",
    "pair_geometry",
    "obstacle_geometry",
    "barrier_row",
    "actuator_rows",
    "qp_project",
    "SPHERE",
    "CYLINDER",
    "ROW",
]

SPHERE, CYLINDER = 0.0, 1.0
"""Obstacle kinds in the packed obstacle table (column 0)."""
ROW = 6
"""Columns of a constraint row: ``g_x, g_y, g_z, b, h`` (NaN for an actuator row), source
(-1 actuator, ``j >= 0`` drone ``j``, ``-2 - k`` obstacle ``k``)."""
_OCTAGON = 8  # faces of the tilt cone's circumscribed pyramid


@law
def braking_barrier(d, d_dot, kappa, brake, distance, floor, gamma):
    """``h = sqrt(2 A (d - D_s)) + d_dot`` and the bound ``q = gamma h^3 + kappa +
    A d_dot / sqrt(2 A (d - D_s))`` of ``-n . a_rel <= q`` (Wang et al. 2017; ``d - D_s``
    floored at ``floor``). Returns ``(h, q)``."""
    root = np.sqrt(2.0 * brake * np.maximum(d - distance, floor))
    h = root + d_dot
    return h, gamma * h * h * h + kappa + brake * d_dot / root


@law
def pair_geometry(dpx, dpy, dpz, dvx, dvy, dvz):
    """Distance ``d = |p_i - p_j|``, its gradient ``n`` (unit, from ``j`` to ``i``), rate
    ``d_dot = n . v_rel`` and curvature term ``kappa = (|v_rel|^2 - d_dot^2) / d``.
    Returns ``(d, nx, ny, nz, d_dot, kappa)``."""
    d = np.sqrt(dpx * dpx + dpy * dpy + dpz * dpz)
    nx, ny, nz = dpx / d, dpy / d, dpz / d
    d_dot = nx * dvx + ny * dvy + nz * dvz
    v2 = dvx * dvx + dvy * dvy + dvz * dvz
    return d, nx, ny, nz, d_dot, np.maximum(v2 - d_dot * d_dot, 0.0) / d


@compiled_part
def obstacle_geometry(ob, px, py, pz, vx, vy, vz):
    """A drone at ``p`` moving at ``v`` against obstacle row ``ob`` (``[kind, cx, cy, cz,
    radius, half_height]``): the distance to its surface and ``(n, d_dot, kappa)`` as
    :func:`pair_geometry`. A sphere's ``kappa`` is exact; a vertical cylinder's is exact beside
    its side and 0 above or below it (the distance to a convex body has a positive
    semi-definite Hessian: leaving that part out only makes the row stricter)."""
    dx, dy = px - ob[1], py - ob[2]
    if ob[0] == SPHERE:
        d, nx, ny, nz, d_dot, kappa = pair_geometry(dx, dy, pz - ob[3], vx, vy, vz)
        return d - ob[4], nx, ny, nz, d_dot, kappa
    rh = np.sqrt(dx * dx + dy * dy)
    over = pz - (ob[3] + ob[5])
    under = (ob[3] - ob[5]) - pz
    dz = over if over > 0.0 else (-under if under > 0.0 else 0.0)
    out = rh - ob[4] if rh > ob[4] else 0.0
    if dz == 0.0:  # beside the side: the horizontal distance, exact curvature
        nx, ny = (dx / rh, dy / rh) if rh > 0.0 else (1.0, 0.0)
        d_dot = nx * vx + ny * vy
        kappa = max(vx * vx + vy * vy - d_dot * d_dot, 0.0) / max(rh, 1e-9)
        return out, nx, ny, 0.0, d_dot, kappa
    d = np.sqrt(out * out + dz * dz)  # above or below: to the nearest point of a cap or rim
    hx, hy = (dx / rh, dy / rh) if rh > 0.0 else (0.0, 0.0)
    nx, ny, nz = hx * out / d, hy * out / d, dz / d
    return d, nx, ny, nz, nx * vx + ny * vy + nz * vz, 0.0


@law
def barrier_row(nx, ny, nz, q, share):
    """Drone ``i``'s row of a barrier: ``-n . a_i <= share q`` (``share = alpha_i / A``).
    Returns ``(g_x, g_y, g_z, b)``."""
    return -nx, -ny, -nz, share * q


@compiled_part
def actuator_rows(rows, k, gravity, mass, min_uz, max_tan, u_max):
    """Rows ``k ..`` of the thrust limits on the acceleration ``a = u / m - g e3``: ``u_z >=
    min_uz``, the tilt cone ``|u_h| <= u_z tan(max_tilt)`` as the 8 faces of its circumscribed
    pyramid (a flyable ``u`` meets them; :func:`~ppfc_mj.control.laws.position.limit_thrust_vector`
    after the filter clips the rest), and ``u_z <= u_max`` where the rotors are limited
    (``u_max`` finite: the sum of the rotors' maxima). Returns the next free row."""
    rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = 0.0, 0.0, -1.0, gravity - min_uz / mass
    rows[k, 4], rows[k, 5] = np.nan, -1.0
    k += 1
    for f in range(_OCTAGON):
        angle = 2.0 * np.pi * f / _OCTAGON
        rows[k, 0], rows[k, 1], rows[k, 2] = np.cos(angle), np.sin(angle), -max_tan
        rows[k, 3], rows[k, 4], rows[k, 5] = max_tan * gravity, np.nan, -1.0
        k += 1
    if np.isfinite(u_max):
        rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = 0.0, 0.0, 1.0, u_max / mass - gravity
        rows[k, 4], rows[k, 5] = np.nan, -1.0
        k += 1
    return k


@compiled_part
def _normal_solve(rows, act, n_act, px, py, pz, work):
    """``r = (N^T N)^-1 N^T p`` for the active rows' normals ``N = [g_j]`` (into ``work[0:3]``)
    and ``z = p - N r`` (returned): Gaussian elimination with partial pivoting on the ``k x k``
    Gram matrix (``k <= 3``; the active normals are independent)."""
    m = work[4:13]  # 3 x 3 row-major Gram matrix, then the right-hand side in work[0:3]
    for a in range(n_act):
        ra = int(act[a])
        work[a] = rows[ra, 0] * px + rows[ra, 1] * py + rows[ra, 2] * pz
        for b in range(n_act):
            rb = int(act[b])
            m[3 * a + b] = (rows[ra, 0] * rows[rb, 0] + rows[ra, 1] * rows[rb, 1]
                            + rows[ra, 2] * rows[rb, 2])  # fmt: skip
    for c in range(n_act):
        piv = c
        for a in range(c + 1, n_act):
            if abs(m[3 * a + c]) > abs(m[3 * piv + c]):
                piv = a
        if piv != c:
            for b in range(n_act):
                m[3 * c + b], m[3 * piv + b] = m[3 * piv + b], m[3 * c + b]
            work[c], work[piv] = work[piv], work[c]
        for a in range(c + 1, n_act):
            f = m[3 * a + c] / m[3 * c + c]
            for b in range(c, n_act):
                m[3 * a + b] -= f * m[3 * c + b]
            work[a] -= f * work[c]
    for c in range(n_act - 1, -1, -1):
        acc = work[c]
        for b in range(c + 1, n_act):
            acc -= m[3 * c + b] * work[b]
        work[c] = acc / m[3 * c + c]
    zx, zy, zz = px, py, pz
    for a in range(n_act):
        ra = int(act[a])
        zx -= work[a] * rows[ra, 0]
        zy -= work[a] * rows[ra, 1]
        zz -= work[a] * rows[ra, 2]
    return zx, zy, zz


@compiled_part
def qp_project(rows, first, count, x0x, x0y, x0z, x, lam, act, work):
    """``min |x - x0|^2`` s.t. ``g_r . x <= b_r`` for rows ``first .. first + count - 1`` of
    ``rows`` (:data:`ROW` columns): Goldfarb and Idnani's dual active-set method with the
    identity Hessian. Writes the optimum into ``x[0:3]`` and the multipliers into
    ``lam[first : first + count]`` (``x = x0 - sum_r lam_r g_r``, ``lam >= 0``). ``act`` (4)
    and ``work`` (16) are scratch. Returns 0 (optimal), 1 (the rows have no common point) or 2
    (no convergence in ``8 count + 8`` steps). Also returns the number of active rows."""
    x[0], x[1], x[2] = x0x, x0y, x0z
    for r in range(first, first + count):
        lam[r] = 0.0
    n_act = 0
    for _ in range(8 * count + 8):
        p, worst = -1, 0.0  # the most violated inactive row, relative to its normal's length
        for r in range(first, first + count):
            active = False
            for a in range(n_act):
                active = active or int(act[a]) == r
            gx, gy, gz = rows[r, 0], rows[r, 1], rows[r, 2]
            norm = np.sqrt(gx * gx + gy * gy + gz * gz)
            v = (gx * x[0] + gy * x[1] + gz * x[2] - rows[r, 3]) / norm
            if not active and v > 1e-12 * (1.0 + abs(rows[r, 3]) / norm) and v > worst:
                p, worst = r, v
        if p < 0:
            return 0, n_act
        # Add row p: in Goldfarb and Idnani's form n . x >= b its normal is n+ = -g_p, and with
        # the active normals N = -G: z = (I - N N^+) n+ (primal step), r = N^+ n+ = -work.
        u_p, nx, ny, nz = 0.0, -rows[p, 0], -rows[p, 1], -rows[p, 2]
        added = False
        for _inner in range(8):
            zx, zy, zz = _normal_solve(rows, act, n_act, nx, ny, nz, work)
            z2 = zx * zx + zy * zy + zz * zz
            t1, k = np.inf, -1  # the dual step at which an active row's multiplier reaches 0
            for a in range(n_act):
                r_a = -work[a]
                if r_a > 1e-14 and lam[int(act[a])] / r_a < t1:
                    t1, k = lam[int(act[a])] / r_a, a
            full = z2 > 1e-20 * (nx * nx + ny * ny + nz * nz)
            s = rows[p, 0] * x[0] + rows[p, 1] * x[1] + rows[p, 2] * x[2] - rows[p, 3]
            t2 = s / z2 if full else np.inf
            if not full and k < 0:
                return 1, n_act
            t = t1 if t1 < t2 else t2
            if full:
                x[0], x[1], x[2] = x[0] + t * zx, x[1] + t * zy, x[2] + t * zz
            for a in range(n_act):
                lam[int(act[a])] += t * work[a]
            u_p += t
            if t2 <= t1:  # row p joins the active set
                act[n_act] = p
                n_act += 1
                lam[p] = u_p
                added = True
                break
            lam[int(act[k])] = 0.0  # the blocking row leaves; row p is tried again
            for a in range(k, n_act - 1):
                act[a] = act[a + 1]
            n_act -= 1
        if not added:
            return 2, n_act
    return 2, n_act


@compiled_part
def _add_barrier(rows, nb, cap, h, nx, ny, nz, q, share, source):
    """Put a barrier row into ``rows[0:cap]`` (``nb`` used): appended while there is room,
    else in place of the row with the largest ``h`` if this one's is smaller. Returns ``nb``."""
    k = nb
    if nb >= cap:
        k = 0
        for r in range(1, nb):
            if rows[r, 4] > rows[k, 4]:
                k = r
        if h >= rows[k, 4]:
            return nb
    else:
        nb += 1
    rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = barrier_row(nx, ny, nz, q, share)
    rows[k, 4], rows[k, 5] = h, source
    return nb


@compiled_part
def filter_drone(i, ux, uy, uz, mass, min_uz, max_tan, pos, vel, par, drones, obstacles, rows,
                 lam, work, tel):  # fmt: skip
    """The safety filter of drone ``i``: its barrier rows (the neighbours within
    ``par[RANGE]``, at most ``par[NEIGHBOURS]`` of them, those of smallest ``h``; every
    obstacle within range) and thrust-limit rows (:func:`actuator_rows`), then the smallest
    change of the commanded acceleration ``a = u / m - g e3`` that meets them
    (:func:`qp_project`). If no barrier row is violated at ``u`` nothing is solved.
    Infeasible: the barrier rows alone (status 1), else the most critical row alone (status 2).

    ``u`` is the flyable thrust vector (N, world). ``par``: ``[gamma, D_s, range, floor,
    D_obstacle, neighbours, actuator rows on, g]``; ``drones`` ``(n, 2)``: ``[alpha_j,
    u_max_j]``; ``obstacles`` ``(k, 6)``. Writes ``tel``, five ``(n, 1)`` arrays:
    ``|a - a_nom|`` (m/s^2), active barrier rows, ``min h`` over the rows (NaN: none in
    range), status, the source of the active row with the largest multiplier (drone ``j``,
    ``-2 - k`` obstacle ``k``, ``-1`` none). Returns the change of ``u`` (N)."""
    gamma, dist, reach, floor, d_obst, g = par[0], par[1], par[2], par[3], par[4], par[7]
    cap = int(par[5])
    alpha = drones[i, 0]
    px, py, pz, vx, vy, vz = pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2]
    nb = 0
    for j in range(pos.shape[0]):
        dx, dy, dz = px - pos[j, 0], py - pos[j, 1], pz - pos[j, 2]
        if j == i or dx * dx + dy * dy + dz * dz >= reach * reach:
            continue
        d, nx, ny, nz, d_dot, kappa = pair_geometry(dx, dy, dz, vx - vel[j, 0], vy - vel[j, 1],
                                                    vz - vel[j, 2])  # fmt: skip
        both = alpha + drones[j, 0]
        h, q = braking_barrier(d, d_dot, kappa, both, dist, floor, gamma)
        nb = _add_barrier(rows, nb, cap, h, nx, ny, nz, q, alpha / both, float(j))
    for k in range(obstacles.shape[0]):
        d, nx, ny, nz, d_dot, kappa = obstacle_geometry(obstacles[k], px, py, pz, vx, vy, vz)
        if d < reach:
            h, q = braking_barrier(d, d_dot, kappa, alpha, d_obst, floor, gamma)
            nb = _add_barrier(rows, nb, nb + 1, h, nx, ny, nz, q, 1.0, -2.0 - k)
    ax, ay, az = ux / mass, uy / mass, uz / mass - g
    h_min, violated = np.nan, False
    for r in range(nb):
        h_min = rows[r, 4] if not rows[r, 4] >= h_min else h_min
        violated = violated or rows[r, 0] * ax + rows[r, 1] * ay + rows[r, 2] * az > rows[r, 3]
    tel[0][i, 0], tel[1][i, 0], tel[2][i, 0] = 0.0, 0.0, h_min
    tel[3][i, 0], tel[4][i, 0] = 0.0, -1.0
    if not violated:
        return 0.0, 0.0, 0.0
    count = nb
    if par[6] != 0.0:
        count = actuator_rows(rows, nb, g, mass, min_uz, max_tan, drones[i, 1])
    act, x = work[16:20], work[20:23]
    status = qp_project(rows, 0, count, ax, ay, az, x, lam, act, work)[0]
    if status != 0 and count > nb:
        tel[3][i, 0] = 1.0
        status = qp_project(rows, 0, nb, ax, ay, az, x, lam, act, work)[0]
    if status != 0:  # the most critical row alone (closed form)
        tel[3][i, 0] = 2.0
        k = 0
        for r in range(1, nb):
            if rows[r, 4] < rows[k, 4]:
                k = r
        for r in range(count):
            lam[r] = 0.0
        gx, gy, gz = rows[k, 0], rows[k, 1], rows[k, 2]
        lam[k] = max(gx * ax + gy * ay + gz * az - rows[k, 3], 0.0) / (gx * gx + gy * gy + gz * gz)
        x[0], x[1], x[2] = ax - lam[k] * gx, ay - lam[k] * gy, az - lam[k] * gz
    best = 0.0
    for r in range(nb):
        if lam[r] > 0.0:
            tel[1][i, 0] += 1.0
            if lam[r] > best:
                best, tel[4][i, 0] = lam[r], rows[r, 5]
    dx, dy, dz = x[0] - ax, x[1] - ay, x[2] - az
    tel[0][i, 0] = np.sqrt(dx * dx + dy * dy + dz * dz)
    return mass * dx, mass * dy, mass * dz
