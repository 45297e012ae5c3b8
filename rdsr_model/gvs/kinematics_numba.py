# Copyright 2026 rdsr_model developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Compiled kernel of ``kinematics.generalized_load`` (numba).

Same mathematics as the vectorised numpy version, which stays the reference
and the fallback; test_kinematics_numba checks that the two agree. Here the
recursions run step by step, which is cheapest compiled:

- forward (``_forward``): per step s from its parent p, the Zanna Omega_s, dOmega_s/dq,
  g_s = g_p exp(Omega_s), Ad_{exp(-Omega_s)}, the coefficients of T(Omega_s) and
  S_s = T(Omega_s) dOmega_s;
- backward (``_subtree_wrenches``): W_p += Ad_{exp(-Omega_s)}^T W_s, W_s the wrench of the
  subtree below s in s's frame; then Q_e = sum_s S_s^T W_s (eq. 15);
- the Jacobian: J_s = Ad_{exp(-Omega_s)} J_p + S_s (``_body_jacobians``), dW_s/dq
  (``_subtree_wrench_derivatives``) and dQ_e/dq (``_load_jacobian``).

Inside, ``tree`` is a :data:`StationArrays`, the station tree's arrays as a named tuple.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .fastmath import FASTMATH
from ..maths.lie import _EXP_SERIES, _TANGENT_SERIES, SERIES_THRESHOLD

_TANGENT = np.ascontiguousarray(_TANGENT_SERIES)
_EXP = np.ascontiguousarray(_EXP_SERIES)
StationArrays = namedtuple(
    'StationArrays', 'parent phi1 phi2 half_length commutator rest col_lo col_hi')
Workspace = namedtuple('Workspace', 'poses ad_inv coef vec6 wide ad_powers small frame scratch '
                                    'transposed reach')


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _series(table, row, t2):
    acc = 0.0
    for k in range(table.shape[1] - 1, -1, -1):
        acc = acc * t2 + table[row, k]
    return acc


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _tangent_coefficients(theta, c, d):
    c[0] = 1.0
    d[0] = 0.0
    t2 = theta * theta
    if theta < SERIES_THRESHOLD:
        for m in range(4):
            c[m + 1] = _series(_TANGENT, m, t2)
        d[3] = _series(_TANGENT, 4, t2)
        d[4] = _series(_TANGENT, 5, t2)
    else:
        t = theta
        s, co = np.sin(t), np.cos(t)
        c[1] = (t * s + 4.0 * co - 4.0) / (2.0 * t2)
        c[2] = (t * (co + 4.0) - 5.0 * s) / (2.0 * t2 * t)
        c[3] = (t * s / 2.0 + co - 1.0) / (t2 * t2)
        c[4] = (t * (co + 2.0) - 3.0 * s) / (2.0 * t2 * t2 * t)
        d[3] = (t2 * co - 5.0 * t * s - 8.0 * co + 8.0) / (2.0 * t2 * t2 * t2)
        d[4] = (-t2 * s - 7.0 * t * co - 8.0 * t + 15.0 * s) / (2.0 * t2 * t2 * t2 * t)
    d[1] = t2 * d[3]
    d[2] = t2 * d[4]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _gemv(out, a, x, alpha, transpose_a):
    """Add alpha * op(a) @ x to out."""
    if transpose_a:
        for k in range(a.shape[0]):
            f = alpha * x[k]
            for i in range(a.shape[1]):
                out[i] += f * a[k, i]
    else:
        for i in range(a.shape[0]):
            acc = 0.0
            for k in range(a.shape[1]):
                acc += a[i, k] * x[k]
            out[i] += alpha * acc


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _exp(xi, g):
    """
    Set g = exp(xi^) (4, 4), written out (Rodrigues).

    With W = w~, W^2 = w w^T - |w|^2 I: R = I + a W + b W^2, p = v + b w x v + c w x (w x v).
    """
    w0, w1, w2 = xi[0], xi[1], xi[2]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    theta = np.sqrt(t2)
    if theta < SERIES_THRESHOLD:
        a, b, c = _series(_EXP, 0, t2), _series(_EXP, 1, t2), _series(_EXP, 2, t2)
    else:
        sn = np.sin(theta)
        a, b, c = sn / theta, (1.0 - np.cos(theta)) / t2, (theta - sn) / (t2 * theta)
    g[0, 0] = 1.0 + b * (w0 * w0 - t2)
    g[0, 1] = -a * w2 + b * w0 * w1
    g[0, 2] = a * w1 + b * w0 * w2
    g[1, 0] = a * w2 + b * w1 * w0
    g[1, 1] = 1.0 + b * (w1 * w1 - t2)
    g[1, 2] = -a * w0 + b * w1 * w2
    g[2, 0] = -a * w1 + b * w2 * w0
    g[2, 1] = a * w0 + b * w2 * w1
    g[2, 2] = 1.0 + b * (w2 * w2 - t2)
    v0, v1, v2 = xi[3], xi[4], xi[5]
    x0, x1, x2 = w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0
    y0, y1, y2 = w1 * x2 - w2 * x1, w2 * x0 - w0 * x2, w0 * x1 - w1 * x0
    g[0, 3] = v0 + b * x0 + c * y0
    g[1, 3] = v1 + b * x1 + c * y1
    g[2, 3] = v2 + b * x2 + c * y2
    g[3, 0] = 0.0
    g[3, 1] = 0.0
    g[3, 2] = 0.0
    g[3, 3] = 1.0


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _adjoint_inverse(g, out):
    """Set out = Ad_g^-1 = [[R^T, 0], [-R^T p~, R^T]] (6, 6), written out."""
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    for i in range(3):
        r0, r1, r2 = g[0, i], g[1, i], g[2, i]      # row i of R^T
        for j in range(3):
            out[i, j] = g[j, i]
            out[3 + i, 3 + j] = g[j, i]
            out[i, 3 + j] = 0.0
        # (R^T p~)_ij = (r x p)_j, r the i-th column of R
        out[3 + i, 0] = -(r1 * p2 - r2 * p1)
        out[3 + i, 1] = -(r2 * p0 - r0 * p2)
        out[3 + i, 2] = -(r0 * p1 - r1 * p0)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _compose(poses, s, parent, g):
    """Set poses[s] = poses[parent] @ g for rigid transforms (last rows 0 0 0 1)."""
    for i in range(3):
        a0, a1, a2 = poses[parent, i, 0], poses[parent, i, 1], poses[parent, i, 2]
        for j in range(4):
            poses[s, i, j] = a0 * g[0, j] + a1 * g[1, j] + a2 * g[2, j]
        poses[s, i, 3] += poses[parent, i, 3]
    poses[s, 3, 0] = 0.0
    poses[s, 3, 1] = 0.0
    poses[s, 3, 2] = 0.0
    poses[s, 3, 3] = 1.0


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _cross_into(out, r, a, b0, x, c, alpha):
    """out[r:r+3, c] += alpha * a[b0:b0+3] x x[:, c] for one column c (x rows 0..2 of a view)."""
    out[r, c] += alpha * (a[b0 + 1] * x[2, c] - a[b0 + 2] * x[1, c])
    out[r + 1, c] += alpha * (a[b0 + 2] * x[0, c] - a[b0] * x[2, c])
    out[r + 2, c] += alpha * (a[b0] * x[1, c] - a[b0 + 1] * x[0, c])


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _coad_apply(out, wrench, x, alpha):
    """Add alpha * M(W) @ x to out, M(W) = [[m~, f~], [f~, 0]] (ad_v^T W = M(W) v)."""
    top = x[:3]
    bottom = x[3:]
    for c in range(x.shape[1]):
        _cross_into(out, 0, wrench, 0, top, c, alpha)
        _cross_into(out, 0, wrench, 3, bottom, c, alpha)
        _cross_into(out, 3, wrench, 3, top, c, alpha)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _ad_transpose_vector(out, xi, y):
    """Set out = ad_xi^T y = [y1 x w + y2 x v; y2 x w]."""
    w0, w1, w2, v0, v1, v2 = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    out[0] = y[1] * w2 - y[2] * w1 + y[4] * v2 - y[5] * v1
    out[1] = y[2] * w0 - y[0] * w2 + y[5] * v0 - y[3] * v2
    out[2] = y[0] * w1 - y[1] * w0 + y[3] * v1 - y[4] * v0
    out[3] = y[4] * w2 - y[5] * w1
    out[4] = y[5] * w0 - y[3] * w2
    out[5] = y[3] * w1 - y[4] * w0


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _ad_into(out, x, y, alpha):
    """Add alpha * ad_x y to out (6,): ad_x y = (w_x x w_y, v_x x w_y + w_x x v_y)."""
    out[0] += alpha * (x[1] * y[2] - x[2] * y[1])
    out[1] += alpha * (x[2] * y[0] - x[0] * y[2])
    out[2] += alpha * (x[0] * y[1] - x[1] * y[0])
    out[3] += alpha * (x[4] * y[2] - x[5] * y[1] + x[1] * y[5] - x[2] * y[4])
    out[4] += alpha * (x[5] * y[0] - x[3] * y[2] + x[2] * y[3] - x[0] * y[5])
    out[5] += alpha * (x[3] * y[1] - x[4] * y[0] + x[0] * y[4] - x[1] * y[3])


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _zanna_step(tree, s, q, xi1, xi2, omega):
    """Set xi1, xi2 (strains at the two collocation points) and Omega_s of step s (Zanna)."""
    phi1, phi2, rest = tree.phi1[s], tree.phi2[s], tree.rest[s]
    for i in range(6):
        a = rest[i]
        b = rest[i]
        for k in range(tree.col_lo[s], tree.col_hi[s]):
            a += phi1[i, k] * q[k]
            b += phi2[i, k] * q[k]
        xi1[i] = a
        xi2[i] = b
    h = tree.half_length[s]
    for i in range(6):
        omega[i] = h * (xi1[i] + xi2[i])
    if tree.commutator[s] != 0.0:
        _ad_into(omega, xi1, xi2, tree.commutator[s])


def workspace(stations: int, n: int) -> Workspace:
    """
    Return the work arrays of the load kernels for a tree of ``stations`` and n columns.

    Allocated once per tree and passed to every call, so that a call allocates none of its
    own per station: poses (S, 4, 4), Ad_{exp(-Omega)} (S, 6, 6), the tangent coefficients
    c, d (2, S, 5), Omega, the dead loads in body axes, W and the collocation strains xi1,
    xi2 (5, S, 6), dOmega/dq, S, J and
    dW/dq (4, S, 6, n), the powers ad_Omega^m dOmega (S, 5, 6, n), six-vectors
    (``SMALL_ROWS``, 6), a 4x4, three (6, n) and one (n, n) scratch, and reach (S,) int.
    """
    return Workspace(
        np.zeros((stations, 4, 4)), np.zeros((stations, 6, 6)), np.zeros((2, stations, 5)),
        np.zeros((5, stations, 6)), np.zeros((4, stations, 6, n)), np.zeros((stations, 5, 6, n)),
        np.zeros((SMALL_ROWS, 6)), np.zeros((4, 4)), np.zeros((3, 6, n)), np.zeros((n, n)),
        np.zeros(stations, dtype=np.int64))


SMALL_ROWS = 11     # six-vectors of scratch: the load's 5, or its Jacobian's 11


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _d_omega(tree, s, xi1, xi2, out):
    """
    Set columns lo:hi of out (6, n) to dOmega_s/dq (Zanna).

    dOmega/dq = h/2 (Phi1 + Phi2) + c (ad_xi1 Phi2 - ad_xi2 Phi1).
    """
    p1, p2, h, c = tree.phi1[s], tree.phi2[s], tree.half_length[s], tree.commutator[s]
    for j in range(tree.col_lo[s], tree.col_hi[s]):
        for i in range(6):
            out[i, j] = h * (p1[i, j] + p2[i, j])
        if c == 0.0:
            continue
        a0, a1, a2, a3, a4, a5 = p1[0, j], p1[1, j], p1[2, j], p1[3, j], p1[4, j], p1[5, j]
        b0, b1, b2, b3, b4, b5 = p2[0, j], p2[1, j], p2[2, j], p2[3, j], p2[4, j], p2[5, j]
        x, y = xi1, xi2
        out[0, j] += c * (x[1] * b2 - x[2] * b1 - (y[1] * a2 - y[2] * a1))
        out[1, j] += c * (x[2] * b0 - x[0] * b2 - (y[2] * a0 - y[0] * a2))
        out[2, j] += c * (x[0] * b1 - x[1] * b0 - (y[0] * a1 - y[1] * a0))
        out[3, j] += c * (x[4] * b2 - x[5] * b1 + x[1] * b5 - x[2] * b4
                          - (y[4] * a2 - y[5] * a1 + y[1] * a5 - y[2] * a4))
        out[4, j] += c * (x[5] * b0 - x[3] * b2 + x[2] * b3 - x[0] * b5
                          - (y[5] * a0 - y[3] * a2 + y[2] * a3 - y[0] * a5))
        out[5, j] += c * (x[3] * b1 - x[4] * b0 + x[0] * b4 - x[1] * b3
                          - (y[3] * a1 - y[4] * a0 + y[0] * a4 - y[1] * a3))


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def station_poses_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi, q,
                         base):
    """Return the pose g_s at every station (eq. 4), without Jacobians."""
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    stations = tree.parent.size
    poses = np.zeros((stations, 4, 4))
    poses[0] = base
    xi1 = np.zeros(6)
    xi2 = np.zeros(6)
    omega = np.zeros(6)
    g = np.zeros((4, 4))
    for s in range(1, stations):
        _zanna_step(tree, s, q, xi1, xi2, omega)
        _exp(omega, g)
        _compose(poses, s, tree.parent[s], g)
    return poses


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _forward(tree, q, base, want_jacobian, poses, omega, xis, d_omega, ad_inv, coef, ad_powers,
             s_vec, g):
    """
    Forward pass over the steps: everything of a step that depends on q alone.

    Sets g_s, Omega_s, the collocation strains xi1, xi2 (``xis``), Ad_{exp(-Omega_s)}, the
    coefficients c_m, d_m of T(Omega_s) (``coef``), and with ``want_jacobian`` dOmega_s
    (6, n), the powers ad_Omega^m dOmega (m = 0..4) and S_s = T(Omega_s) dOmega_s =
    sum_m c_m ad_Omega^m dOmega_s. Only the columns lo:hi of a step are written (and read),
    but S_s whole: S_s is zero elsewhere. g (4, 4) is scratch.
    """
    poses[0] = base
    for s in range(1, tree.parent.size):
        _zanna_step(tree, s, q, xis[0, s], xis[1, s], omega[s])
        _exp(omega[s], g)
        _adjoint_inverse(g, ad_inv[s])
        _compose(poses, s, tree.parent[s], g)
        om = omega[s]
        _tangent_coefficients(np.sqrt(om[0] ** 2 + om[1] ** 2 + om[2] ** 2), coef[0, s],
                              coef[1, s])
        if not want_jacobian:
            continue
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        _d_omega(tree, s, xis[0, s], xis[1, s], d_omega[s])
        s_vec[s] = 0.0
        powers = ad_powers[s]
        for i in range(6):
            for j in range(lo, hi):
                powers[0, i, j] = d_omega[s, i, j]
        w0, w1, w2, v0, v1, v2 = om[0], om[1], om[2], om[3], om[4], om[5]
        for r in range(1, 5):
            y, out = powers[r - 1], powers[r]
            for j in range(lo, hi):
                out[0, j] = w1 * y[2, j] - w2 * y[1, j]
                out[1, j] = w2 * y[0, j] - w0 * y[2, j]
                out[2, j] = w0 * y[1, j] - w1 * y[0, j]
                out[3, j] = v1 * y[2, j] - v2 * y[1, j] + w1 * y[5, j] - w2 * y[4, j]
                out[4, j] = v2 * y[0, j] - v0 * y[2, j] + w2 * y[3, j] - w0 * y[5, j]
                out[5, j] = v0 * y[1, j] - v1 * y[0, j] + w0 * y[4, j] - w1 * y[3, j]
        c = coef[0, s]
        for i in range(6):
            for j in range(lo, hi):
                s_vec[s, i, j] = (c[0] * powers[0, i, j] + c[1] * powers[1, i, j]
                                  + c[2] * powers[2, i, j] + c[3] * powers[3, i, j]
                                  + c[4] * powers[4, i, j])


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _subtree_wrenches(tree, poses, ad_inv, dead, follower, dead_body, wrench):
    """
    Set W_s, the wrench of the subtree below s in s's frame, and F_dead in body axes.

    F_s = follower_s + R_s^T dead_s; W_parent += Ad_{exp(-Omega_s)}^T W_s, from the tips down.
    """
    stations = tree.parent.size
    for s in range(stations):
        for i in range(3):
            m = f = 0.0
            for k in range(3):
                m += poses[s, k, i] * dead[s, k]
                f += poses[s, k, i] * dead[s, 3 + k]
            dead_body[s, i] = m
            dead_body[s, 3 + i] = f
        for i in range(6):
            wrench[s, i] = follower[s, i] + dead_body[s, i]
    for s in range(stations - 1, 0, -1):
        p = tree.parent[s]
        for i in range(6):
            acc = 0.0
            for k in range(6):
                acc += ad_inv[s, k, i] * wrench[s, k]
            wrench[p, i] += acc


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _load_without_jacobian(tree, omega, xis, coef_c, wrench, load, small):
    """
    Q_e = sum_s dOmega_s^T y_s, y_s = T_s^T W_s = sum_m c_m (ad_Omega^T)^m W_s (eq. 15).

    dOmega^T y = h/2 (Phi1 + Phi2)^T y + c (Phi2^T ad_xi1^T y - Phi1^T ad_xi2^T y), from the
    collocation strains: dOmega itself is not formed. ``small`` (5, 6) is scratch.
    """
    dual, next_dual, y, y1, y2 = small[0], small[1], small[2], small[3], small[4]
    load[:] = 0.0
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        if hi == lo:
            continue
        for i in range(6):
            dual[i] = wrench[s, i]
            y[i] = coef_c[s, 0] * dual[i]
        for m in range(1, 5):
            _ad_transpose_vector(next_dual, omega[s], dual)
            for i in range(6):
                dual[i] = next_dual[i]
                y[i] += coef_c[s, m] * dual[i]
        h, c = tree.half_length[s], tree.commutator[s]
        p1, p2 = tree.phi1[s], tree.phi2[s]
        if c != 0.0:
            _ad_transpose_vector(y1, xis[0, s], y)
            _ad_transpose_vector(y2, xis[1, s], y)
        for j in range(lo, hi):
            acc = 0.0
            for i in range(6):
                acc += h * (p1[i, j] + p2[i, j]) * y[i]
            if c != 0.0:
                for i in range(6):
                    acc += c * (p2[i, j] * y1[i] - p1[i, j] * y2[i])
            load[j] += acc


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _apply6(out, a, b, transpose_a, c0, c1):
    """Add op(a) @ b to out in columns c0:c1, a (6, 6), op(a) = a or a^T; b, out (6, n)."""
    for i in range(6):
        row = out[i]
        for k in range(6):
            f = a[k, i] if transpose_a else a[i, k]
            term = b[k]
            for j in range(c0, c1):
                row[j] += f * term[j]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _body_jacobians(tree, ad_inv, s_vec, jac, reach):
    """
    Set J_s = Ad_{exp(-Omega_s)} J_parent + S_s, and reach_s.

    J_s is nonzero only in the columns of s and its ancestors, [0, reach_s); only those
    are written (and read).
    """
    reach[0] = 0
    for s in range(1, s_vec.shape[0]):
        p = tree.parent[s]
        reach[s] = max(reach[p], tree.col_hi[s])
        for i in range(6):
            for j in range(reach[s]):
                jac[s, i, j] = s_vec[s, i, j]
        _apply6(jac[s], ad_inv[s], jac[p], False, 0, reach[p])


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _is_zero(v):
    for x in v:
        if x != 0.0:
            return False
    return True


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _subtree_wrench_derivatives(tree, ad_inv, s_vec, jac, reach, dead, dead_body, wrench,
                                d_wrench, moved):
    """
    Set dW_s/dq (6, n) for every station.

    d(R^T f)/dq = (R^T f)~ omega_J for the dead loads (followers are constant), then
    dW_parent += Ad_{exp(-Omega_s)}^T (dW_s - M(W_s) S_s), from the tips down.
    """
    for s in range(s_vec.shape[0]):
        d_wrench[s] = 0.0
        if _is_zero(dead[s]):
            continue
        angular = jac[s, :3, : reach[s]]
        for c in range(reach[s]):
            _cross_into(d_wrench[s], 0, dead_body[s], 0, angular, c, 1.0)
            _cross_into(d_wrench[s], 3, dead_body[s], 3, angular, c, 1.0)
    for s in range(s_vec.shape[0] - 1, 0, -1):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        moved[:] = d_wrench[s]
        _coad_apply(moved[:, lo:hi], wrench[s], s_vec[s, :, lo:hi], -1.0)
        _apply6(d_wrench[tree.parent[s]], ad_inv[s], moved, True, 0, moved.shape[1])


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _tangent_gradient(s, omega, d_omega, coef_c, coef_d, ad_powers, duals, combined, lo, hi,
                      out):
    """
    Set out[:, :hi - lo] = d(W^T T(Omega) dOmega_j)/dOmega for each column j of step s.

    Through theta (the d_m terms) and through the powers of ad_Omega (the c_m terms):
    -sum_ell M((ad_Omega^T)^ell W) sum_r c_{r+ell+1} ad_Omega^r dOmega_j, with
    ``duals[m]`` = (ad_Omega^T)^m W and M(W) v = (m x v_w + f x v_v, f x v_w). M is linear
    in W, so that is -sum_r M(D_r) ad_Omega^r dOmega_j, D_r = sum_ell c_{r+ell+1} duals[ell]
    (``combined[r]``; ``combined[4]`` = sum_m d_m duals[m], the theta term's).
    """
    om, d_om, powers = omega[s], d_omega[s], ad_powers[s]
    for i in range(6):
        acc = 0.0
        for m in range(1, 5):
            acc += coef_d[s, m] * duals[m, i]
        combined[4, i] = acc
        for r in range(4):
            acc = 0.0
            for ell in range(4 - r):
                acc += coef_c[s, r + ell + 1] * duals[ell, i]
            combined[r, i] = acc
    e = combined[4]
    for col in range(lo, hi):
        j = col - lo
        theta_part = (e[0] * d_om[0, col] + e[1] * d_om[1, col] + e[2] * d_om[2, col]
                      + e[3] * d_om[3, col] + e[4] * d_om[4, col] + e[5] * d_om[5, col])
        out[0, j] = theta_part * om[0]
        out[1, j] = theta_part * om[1]
        out[2, j] = theta_part * om[2]
        out[3, j] = out[4, j] = out[5, j] = 0.0
    for r in range(4):
        m0, m1, m2 = combined[r, 0], combined[r, 1], combined[r, 2]
        f0, f1, f2 = combined[r, 3], combined[r, 4], combined[r, 5]
        power = powers[r]
        for col in range(lo, hi):
            j = col - lo
            v0, v1, v2 = power[0, col], power[1, col], power[2, col]
            u0, u1, u2 = power[3, col], power[4, col], power[5, col]
            out[0, j] -= m1 * v2 - m2 * v1 + f1 * u2 - f2 * u1
            out[1, j] -= m2 * v0 - m0 * v2 + f2 * u0 - f0 * u2
            out[2, j] -= m0 * v1 - m1 * v0 + f0 * u1 - f1 * u0
            out[3, j] -= f1 * v2 - f2 * v1
            out[4, j] -= f2 * v0 - f0 * v2
            out[5, j] -= f0 * v1 - f1 * v0


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def _load_jacobian(tree, omega, xis, d_omega, coef_c, coef_d, ad_powers, s_vec, wrench,
                   d_wrench, d_load, scratch, transposed, small):
    """
    dQ_e/dq = sum_s [S_s^T dW_s + (dS_s/dq)^T W_s], into ``d_load``.

    dS/dq splits into G, the gradient of T(Omega) (``_tangent_gradient``), times dOmega, and
    T(Omega)^T W contracted with d2Omega/dq2 = c (ad_{Phi1_a} Phi2_b + ad_{Phi1_b} Phi2_a),
    which gives C^T Phi2 + Phi2^T C, C = c M(T^T W) Phi1. With dOmega = h (Phi1 + Phi2) +
    c (ad_xi1 Phi2 - ad_xi2 Phi1), the block of step s is

        G^T dOmega + C^T Phi2 + Phi2^T C = F2^T Phi1 + F1^T Phi2 + Phi2^T C,
        F1 = h G + c ad_xi1^T G + C,   F2 = h G - c ad_xi2^T G,

    read over the nonzeros of Phi1 and Phi2 alone: a basis column has one (its strain's).
    """
    duals, t_w = small[:5], small[5]
    f1, c_phi1, f2 = scratch[0], scratch[1], scratch[2]
    n = d_load.shape[1]
    d_load[:] = 0.0
    transposed[:] = 0.0         # the blocks' F2^T Phi1 + F1^T Phi2, transposed
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        if hi == lo:
            continue
        d_w = d_wrench[s]
        for i in range(lo, hi):     # S_s^T dW_s, rows lo:hi
            e0, e1, e2 = s_vec[s, 0, i], s_vec[s, 1, i], s_vec[s, 2, i]
            e3, e4, e5 = s_vec[s, 3, i], s_vec[s, 4, i], s_vec[s, 5, i]
            row = d_load[i]
            for j in range(n):
                row[j] += (e0 * d_w[0, j] + e1 * d_w[1, j] + e2 * d_w[2, j] + e3 * d_w[3, j]
                           + e4 * d_w[4, j] + e5 * d_w[5, j])
        duals[0] = wrench[s]
        for m in range(1, 5):
            _ad_transpose_vector(duals[m], omega[s], duals[m - 1])
        _tangent_gradient(s, omega, d_omega, coef_c, coef_d, ad_powers, duals, small[6:],
                          lo, hi, f1)
        h, c = tree.half_length[s], tree.commutator[s]
        p1, p2 = tree.phi1[s], tree.phi2[s]
        for i in range(6):
            acc = 0.0
            for m in range(5):
                acc += coef_c[s, m] * duals[m, i]
            t_w[i] = c * acc            # c T^T W
        for a in range(hi - lo):     # the duals are spent: rows 0, 1 hold ad_xi^T G
            g = f1[:, a]
            _ad_transpose_vector(duals[0], xis[0, s], g)
            _ad_transpose_vector(duals[1], xis[1, s], g)
            v0, v1, v2 = p1[0, lo + a], p1[1, lo + a], p1[2, lo + a]
            u0, u1, u2 = p1[3, lo + a], p1[4, lo + a], p1[5, lo + a]
            c_phi1[0, a] = t_w[1] * v2 - t_w[2] * v1 + t_w[4] * u2 - t_w[5] * u1
            c_phi1[1, a] = t_w[2] * v0 - t_w[0] * v2 + t_w[5] * u0 - t_w[3] * u2
            c_phi1[2, a] = t_w[0] * v1 - t_w[1] * v0 + t_w[3] * u1 - t_w[4] * u0
            c_phi1[3, a] = t_w[4] * v2 - t_w[5] * v1
            c_phi1[4, a] = t_w[5] * v0 - t_w[3] * v2
            c_phi1[5, a] = t_w[3] * v1 - t_w[4] * v0
            for i in range(6):
                f2[i, a] = h * g[i] - c * duals[1, i]
                g[i] = h * g[i] + c * duals[0, i] + c_phi1[i, a]    # F1, over G
        for b in range(hi - lo):
            row, row_t = d_load[lo + b], transposed[lo + b]
            for k in range(6):
                a1, a2 = p1[k, lo + b], p2[k, lo + b]
                if a1 == 0.0 and a2 == 0.0:
                    continue
                for a in range(hi - lo):
                    row_t[lo + a] += a1 * f2[k, a] + a2 * f1[k, a]
                    row[lo + a] += a2 * c_phi1[k, a]
    for i in range(n):
        for j in range(n):
            d_load[i, j] += transposed[j, i]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def load_only(tree, q, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small,
              frame, load):
    """Set ``load`` to Q_e (eq. 15) alone; ``tree`` a :data:`StationArrays`, the rest work."""
    omega, dead_body, wrench, xis = vec6[0], vec6[1], vec6[2], vec6[3:]
    _forward(tree, q, base, False, poses, omega, xis, wide[0], ad_inv, coef, ad_powers, wide[1],
             frame)
    _subtree_wrenches(tree, poses, ad_inv, dead, follower, dead_body, wrench)
    _load_without_jacobian(tree, omega, xis, coef[0], wrench, load, small)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def generalized_load_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                            q, base, dead, follower, want_jacobian, poses, ad_inv, coef, vec6,
                            wide, ad_powers, small, frame, scratch, transposed, reach, load,
                            d_load):
    """
    Set ``load`` to Q_e (eq. 15) and, with ``want_jacobian``, ``d_load`` to dQ_e/dq.

    The tree's arrays come one by one (numba dispatches on arrays fastest) and are packed
    into a :data:`StationArrays` here; poses ... reach are the tree's ``workspace``.
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    if not want_jacobian:
        load_only(tree, q, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers,
                  small, frame, load)
        return
    omega, dead_body, wrench, xis = vec6[0], vec6[1], vec6[2], vec6[3:]
    d_omega, s_vec, jac, d_wrench = wide[0], wide[1], wide[2], wide[3]
    _forward(tree, q, base, True, poses, omega, xis, d_omega, ad_inv, coef, ad_powers, s_vec,
             frame)
    _subtree_wrenches(tree, poses, ad_inv, dead, follower, dead_body, wrench)
    load[:] = 0.0
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        _gemv(load[lo:hi], s_vec[s, :, lo:hi], wrench[s], 1.0, True)
    _body_jacobians(tree, ad_inv, s_vec, jac, reach)
    _subtree_wrench_derivatives(tree, ad_inv, s_vec, jac, reach, dead, dead_body, wrench,
                                d_wrench, scratch[2])
    _load_jacobian(tree, omega, xis, d_omega, coef[0], coef[1], ad_powers, s_vec, wrench,
                   d_wrench, d_load, scratch, transposed, small)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def generalized_loads_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                             q, base, dead, follower, poses, ad_inv, coef, vec6, wide,
                             ad_powers, small, frame, loads):
    """
    Set ``loads`` to Q_e (eq. 15) of each of k load cases, dead and follower (k, S, 6): (k, n).

    One forward pass serves every case; each case's backward pass is that of
    ``generalized_load_kernel`` without the Jacobian, so row i equals its Q_e of case i.
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    omega, dead_body, wrench, xis = vec6[0], vec6[1], vec6[2], vec6[3:]
    _forward(tree, q, base, False, poses, omega, xis, wide[0], ad_inv, coef, ad_powers, wide[1],
             frame)
    for k in range(dead.shape[0]):
        _subtree_wrenches(tree, poses, ad_inv, dead[k], follower[k], dead_body, wrench)
        _load_without_jacobian(tree, omega, xis, coef[0], wrench, loads[k], small)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def station_jacobians_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                             q, base, poses, ad_inv, coef, vec6, wide, ad_powers, frame, reach,
                             jac):
    """Set the poses (S, 4, 4) and ``jac``, every station's body Jacobian (S, 6, n) (eq. 9)."""
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    _forward(tree, q, base, True, poses, vec6[0], vec6[3:], wide[0], ad_inv, coef, ad_powers,
             wide[1], frame)
    jac[:] = 0.0
    _body_jacobians(tree, ad_inv, wide[1], jac, reach)
