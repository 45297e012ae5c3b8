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

from ..maths.lie import _EXP_SERIES, _TANGENT_SERIES, SERIES_THRESHOLD

_TANGENT = np.ascontiguousarray(_TANGENT_SERIES)
_EXP = np.ascontiguousarray(_EXP_SERIES)
StationArrays = namedtuple(
    'StationArrays', 'parent phi1 phi2 half_length commutator rest col_lo col_hi')


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _skew(v, out, r0, c0):
    out[r0, c0 + 1] = -v[2]
    out[r0, c0 + 2] = v[1]
    out[r0 + 1, c0] = v[2]
    out[r0 + 1, c0 + 2] = -v[0]
    out[r0 + 2, c0] = -v[1]
    out[r0 + 2, c0 + 1] = v[0]


@njit(cache=True, fastmath=True, error_model='numpy')
def _series(table, row, t2):
    acc = 0.0
    for k in range(table.shape[1] - 1, -1, -1):
        acc = acc * t2 + table[row, k]
    return acc


@njit(cache=True, fastmath=True, error_model='numpy')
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


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _gemm(out, a, b, alpha, transpose_a):
    """Add alpha * op(a) @ b to out, op(a) = a or a^T, by plain loops (no allocation)."""
    rows = a.shape[1] if transpose_a else a.shape[0]
    inner = a.shape[0] if transpose_a else a.shape[1]
    for i in range(rows):
        for k in range(inner):
            f = alpha * (a[k, i] if transpose_a else a[i, k])
            if f != 0.0:
                for j in range(b.shape[1]):
                    out[i, j] += f * b[k, j]


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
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


@njit(cache=True, fastmath=True, error_model='numpy')
def _exp(xi, g, w, w2):
    """Set g = exp(xi^) (4, 4); w, w2 (3, 3) are scratch (no allocation)."""
    t2 = xi[0] ** 2 + xi[1] ** 2 + xi[2] ** 2
    theta = np.sqrt(t2)
    if theta < SERIES_THRESHOLD:
        a, b, c = _series(_EXP, 0, t2), _series(_EXP, 1, t2), _series(_EXP, 2, t2)
    else:
        s = np.sin(theta)
        a, b, c = s / theta, (1.0 - np.cos(theta)) / t2, (theta - s) / (t2 * theta)
    w[:] = 0.0
    _skew(xi, w, 0, 0)
    w2[:] = 0.0
    _gemm(w2, w, w, 1.0, False)
    g[:] = 0.0
    for i in range(3):
        for j in range(3):
            g[i, j] = a * w[i, j] + b * w2[i, j]
            g[i, 3] += (b * w[i, j] + c * w2[i, j]) * xi[3 + j]
        g[i, i] += 1.0
        g[i, 3] += xi[3 + i]
    g[3, 3] = 1.0


@njit(cache=True, fastmath=True, error_model='numpy')
def _adjoint_inverse(g, out, p):
    """Set out = [[R^T, 0], [-R^T p~, R^T]] (6, 6); p (3, 3) is scratch."""
    out[:] = 0.0
    p[:] = 0.0
    _skew(g[:3, 3], p, 0, 0)
    for i in range(3):
        for j in range(3):
            out[i, j] = g[j, i]
            out[3 + i, 3 + j] = g[j, i]
            acc = 0.0
            for k in range(3):
                acc += g[k, i] * p[k, j]
            out[3 + i, j] = -acc


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _cross_into(out, r, a, b0, x, c, alpha):
    """out[r:r+3, c] += alpha * a[b0:b0+3] x x[:, c] for one column c (x rows 0..2 of a view)."""
    out[r, c] += alpha * (a[b0 + 1] * x[2, c] - a[b0 + 2] * x[1, c])
    out[r + 1, c] += alpha * (a[b0 + 2] * x[0, c] - a[b0] * x[2, c])
    out[r + 2, c] += alpha * (a[b0] * x[1, c] - a[b0 + 1] * x[0, c])


@njit(cache=True, fastmath=True, error_model='numpy')
def _ad_apply(out, xi, x, alpha):
    """Add alpha * ad_xi @ x to out, x (6, w), using ad = [[w~, 0], [v~, w~]]."""
    top = x[:3]
    bottom = x[3:]
    for c in range(x.shape[1]):
        _cross_into(out, 0, xi, 0, top, c, alpha)
        _cross_into(out, 3, xi, 3, top, c, alpha)
        _cross_into(out, 3, xi, 0, bottom, c, alpha)


@njit(cache=True, fastmath=True, error_model='numpy')
def _coad_apply(out, wrench, x, alpha):
    """Add alpha * M(W) @ x to out, M(W) = [[m~, f~], [f~, 0]] (ad_v^T W = M(W) v)."""
    top = x[:3]
    bottom = x[3:]
    for c in range(x.shape[1]):
        _cross_into(out, 0, wrench, 0, top, c, alpha)
        _cross_into(out, 0, wrench, 3, bottom, c, alpha)
        _cross_into(out, 3, wrench, 3, top, c, alpha)


@njit(cache=True, fastmath=True, error_model='numpy')
def _ad_transpose_vector(out, xi, y):
    """Set out = ad_xi^T y = [y1 x w + y2 x v; y2 x w]."""
    w0, w1, w2, v0, v1, v2 = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    out[0] = y[1] * w2 - y[2] * w1 + y[4] * v2 - y[5] * v1
    out[1] = y[2] * w0 - y[0] * w2 + y[5] * v0 - y[3] * v2
    out[2] = y[0] * w1 - y[1] * w0 + y[3] * v1 - y[4] * v0
    out[3] = y[4] * w2 - y[5] * w1
    out[4] = y[5] * w0 - y[3] * w2
    out[5] = y[3] * w1 - y[4] * w0


@njit(cache=True, fastmath=True, error_model='numpy')
def _zanna_step(tree, s, q, xi1, xi2, omega):
    """Set xi1, xi2 (strains at the two collocation points) and Omega_s of step s (Zanna)."""
    lo, hi = tree.col_lo[s], tree.col_hi[s]
    xi1[:] = tree.rest[s]
    xi2[:] = tree.rest[s]
    _gemv(xi1, tree.phi1[s, :, lo:hi], q[lo:hi], 1.0, False)
    _gemv(xi2, tree.phi2[s, :, lo:hi], q[lo:hi], 1.0, False)
    for i in range(6):
        omega[i] = tree.half_length[s] * (xi1[i] + xi2[i])
    if tree.commutator[s] != 0.0:
        _ad_apply(omega.reshape(6, 1), xi1, xi2.reshape(6, 1), tree.commutator[s])


@njit(cache=True, fastmath=True, error_model='numpy')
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
    scratch = np.zeros((2, 3, 3))
    for s in range(1, stations):
        _zanna_step(tree, s, q, xi1, xi2, omega)
        _exp(omega, g, scratch[0], scratch[1])
        _gemm(poses[s], poses[tree.parent[s]], g, 1.0, False)
    return poses


@njit(cache=True, fastmath=True, error_model='numpy')
def _forward(tree, q, base, want_jacobian):
    """
    Forward pass over the steps: everything of a step that depends on q alone.

    Returns g_s, Omega_s, dOmega_s (6, n), Ad_{exp(-Omega_s)}, the coefficients c_m, d_m of
    T(Omega_s), and with ``want_jacobian`` the powers ad_Omega^m dOmega (m = 0..4) and
    S_s = T(Omega_s) dOmega_s = sum_m c_m ad_Omega^m dOmega_s.
    """
    stations, n = tree.parent.size, q.size
    poses = np.zeros((stations, 4, 4))
    poses[0] = base
    omega = np.zeros((stations, 6))
    d_omega = np.zeros((stations, 6, n))
    ad_inv = np.zeros((stations, 6, 6))
    coef_c = np.zeros((stations, 5))
    coef_d = np.zeros((stations, 5))
    wide = n if want_jacobian else 0    # the residual alone needs neither
    ad_powers = np.zeros((stations, 5, 6, wide))
    s_vec = np.zeros((stations, 6, wide))
    xi1 = np.zeros(6)
    xi2 = np.zeros(6)
    g = np.zeros((4, 4))
    scratch = np.zeros((3, 3, 3))
    for s in range(1, stations):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        phi1, phi2 = tree.phi1[s, :, lo:hi], tree.phi2[s, :, lo:hi]
        d_om = d_omega[s, :, lo:hi]
        _zanna_step(tree, s, q, xi1, xi2, omega[s])
        # dOmega/dq = h/2 (Phi1 + Phi2) + c (ad_xi1 Phi2 - ad_xi2 Phi1)
        for i in range(6):
            for j in range(hi - lo):
                d_om[i, j] = tree.half_length[s] * (phi1[i, j] + phi2[i, j])
        if tree.commutator[s] != 0.0:
            _ad_apply(d_om, xi1, phi2, tree.commutator[s])
            _ad_apply(d_om, xi2, phi1, -tree.commutator[s])
        _exp(omega[s], g, scratch[0], scratch[1])
        _adjoint_inverse(g, ad_inv[s], scratch[2])
        _gemm(poses[s], poses[tree.parent[s]], g, 1.0, False)
        theta = np.sqrt(omega[s, 0] ** 2 + omega[s, 1] ** 2 + omega[s, 2] ** 2)
        _tangent_coefficients(theta, coef_c[s], coef_d[s])
        if not want_jacobian:
            continue
        ad_powers[s, 0, :, lo:hi] = d_om
        for r in range(1, 5):
            _ad_apply(ad_powers[s, r, :, lo:hi], omega[s], ad_powers[s, r - 1, :, lo:hi], 1.0)
        for m in range(5):
            cm = coef_c[s, m]
            for i in range(6):
                for j in range(lo, hi):
                    s_vec[s, i, j] += cm * ad_powers[s, m, i, j]
    return poses, omega, d_omega, ad_inv, coef_c, coef_d, ad_powers, s_vec


@njit(cache=True, fastmath=True, error_model='numpy')
def _subtree_wrenches(tree, poses, ad_inv, dead, follower):
    """
    Return W_s, the wrench of the subtree below s in s's frame, and F_dead in body axes.

    F_s = follower_s + R_s^T dead_s; W_parent += Ad_{exp(-Omega_s)}^T W_s, from the tips down.
    """
    stations = tree.parent.size
    dead_body = np.zeros((stations, 6))
    for s in range(stations):
        rot = poses[s, :3, :3]
        _gemv(dead_body[s, :3], rot, dead[s, :3], 1.0, True)
        _gemv(dead_body[s, 3:], rot, dead[s, 3:], 1.0, True)
    wrench = follower + dead_body
    for s in range(stations - 1, 0, -1):
        _gemv(wrench[tree.parent[s]], ad_inv[s], wrench[s], 1.0, True)
    return wrench, dead_body


@njit(cache=True, fastmath=True, error_model='numpy')
def _load_without_jacobian(tree, omega, d_omega, coef_c, wrench, n):
    """Q_e = sum_s dOmega_s^T (T_s^T W_s), with T^T W = sum_m c_m (ad_Omega^T)^m W (eq. 15)."""
    load = np.zeros(n)
    dual = np.zeros(6)
    next_dual = np.zeros(6)
    t_w = np.zeros(6)
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        if hi == lo:
            continue
        dual[:] = wrench[s]
        t_w[:] = 0.0
        for m in range(5):
            for i in range(6):
                t_w[i] += coef_c[s, m] * dual[i]
            if m < 4:
                _ad_transpose_vector(next_dual, omega[s], dual)
                dual[:] = next_dual
        _gemv(load[lo:hi], d_omega[s, :, lo:hi], t_w, 1.0, True)
    return load


@njit(cache=True, fastmath=True, error_model='numpy')
def _body_jacobians(tree, ad_inv, s_vec):
    """
    Return J_s = Ad_{exp(-Omega_s)} J_parent + S_s, and reach_s.

    J_s is nonzero only in the columns of s and its ancestors, [0, reach_s).
    """
    stations, n = s_vec.shape[0], s_vec.shape[2]
    reach = np.zeros(stations, dtype=np.int64)
    jac = np.zeros((stations, 6, n))
    for s in range(1, stations):
        p = tree.parent[s]
        reach[s] = max(reach[p], tree.col_hi[s])
        jac[s] = s_vec[s]
        _gemm(jac[s, :, : reach[s]], ad_inv[s], jac[p, :, : reach[s]], 1.0, False)
    return jac, reach


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _is_zero(v):
    for x in v:
        if x != 0.0:
            return False
    return True


@njit(cache=True, fastmath=True, error_model='numpy')
def _subtree_wrench_derivatives(tree, ad_inv, s_vec, jac, reach, dead, dead_body, wrench):
    """
    Return dW_s/dq (6, n) for every station.

    d(R^T f)/dq = (R^T f)~ omega_J for the dead loads (followers are constant), then
    dW_parent += Ad_{exp(-Omega_s)}^T (dW_s - M(W_s) S_s), from the tips down.
    """
    stations, n = s_vec.shape[0], s_vec.shape[2]
    d_wrench = np.zeros((stations, 6, n))
    for s in range(stations):
        if _is_zero(dead[s]):
            continue
        angular = jac[s, :3, : reach[s]]
        for c in range(reach[s]):
            _cross_into(d_wrench[s], 0, dead_body[s], 0, angular, c, 1.0)
            _cross_into(d_wrench[s], 3, dead_body[s], 3, angular, c, 1.0)
    moved = np.zeros((6, n))
    for s in range(stations - 1, 0, -1):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        moved[:] = d_wrench[s]
        _coad_apply(moved[:, lo:hi], wrench[s], s_vec[s, :, lo:hi], -1.0)
        _gemm(d_wrench[tree.parent[s]], ad_inv[s], moved, 1.0, True)
    return d_wrench


@njit(cache=True, fastmath=True, error_model='numpy')
def _tangent_gradient(s, omega, d_omega, coef_c, coef_d, ad_powers, duals, lo, hi, out,
                      partial):
    """
    Set out = d(W^T T(Omega) dOmega_j)/dOmega for each column j of step s (6, hi - lo).

    Through theta (the d_m terms) and through the powers of ad_Omega (the c_m terms);
    ``duals[m]`` = (ad_Omega^T)^m W; ``partial`` is scratch of the shape of ``out``.
    """
    w = hi - lo
    d_om = d_omega[s, :, lo:hi]
    out[:] = 0.0
    for m in range(1, 5):
        for j in range(w):
            acc = 0.0
            for i in range(6):
                acc += duals[m, i] * d_om[i, j]
            for i in range(3):
                out[i, j] += coef_d[s, m] * acc * omega[s, i]
    for ell in range(4):
        partial[:] = 0.0
        for r in range(4 - ell):
            cr = coef_c[s, r + ell + 1]
            for i in range(6):
                for j in range(w):
                    partial[i, j] += cr * ad_powers[s, r, i, lo + j]
        _coad_apply(out, duals[ell], partial, -1.0)


@njit(cache=True, fastmath=True, error_model='numpy')
def _load_jacobian(tree, omega, d_omega, coef_c, coef_d, ad_powers, s_vec, wrench, d_wrench):
    """
    dQ_e/dq = sum_s [S_s^T dW_s + (dS_s/dq)^T W_s].

    dS/dq splits into the gradient of T(Omega) (``_tangent_gradient``) times dOmega, and
    T(Omega)^T W contracted with d2Omega/dq2 = c (ad_{Phi1_a} Phi2_b + ad_{Phi1_b} Phi2_a).
    """
    n = s_vec.shape[2]
    d_load = np.zeros((n, n))
    duals = np.zeros((5, 6))
    gradient = np.zeros((6, n))
    scratch = np.zeros((6, n))
    t_w = np.zeros(6)
    m_phi1 = np.zeros((6, n))
    cross = np.zeros((n, n))
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        if hi == lo:
            continue
        w = hi - lo
        _gemm(d_load[lo:hi], s_vec[s, :, lo:hi], d_wrench[s], 1.0, True)
        duals[0] = wrench[s]
        for m in range(1, 5):
            _ad_transpose_vector(duals[m], omega[s], duals[m - 1])
        grad = gradient[:, :w]
        _tangent_gradient(s, omega, d_omega, coef_c, coef_d, ad_powers, duals, lo, hi, grad,
                          scratch[:, :w])
        _gemm(d_load[lo:hi, lo:hi], grad, d_omega[s, :, lo:hi], 1.0, True)
        if tree.commutator[s] != 0.0:
            t_w[:] = 0.0
            for m in range(5):
                for i in range(6):
                    t_w[i] += coef_c[s, m] * duals[m, i]
            m1 = m_phi1[:, :w]
            m1[:] = 0.0
            _coad_apply(m1, t_w, tree.phi1[s, :, lo:hi], 1.0)
            block = cross[:w, :w]
            block[:] = 0.0
            _gemm(block, m1, tree.phi2[s, :, lo:hi], tree.commutator[s], True)
            for i in range(w):
                for j in range(w):
                    d_load[lo + i, lo + j] += block[i, j] + block[j, i]
    return d_load


@njit(cache=True, fastmath=True, error_model='numpy')
def generalized_load_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                            q, base, dead, follower, want_jacobian):
    """
    Return Q_e (eq. 15) and dQ_e/dq (zeros unless ``want_jacobian``).

    The tree's arrays come one by one (numba dispatches on arrays fastest) and are packed
    into a :data:`StationArrays` here.
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    n = q.size
    poses, omega, d_omega, ad_inv, coef_c, coef_d, ad_powers, s_vec = _forward(
        tree, q, base, want_jacobian)
    wrench, dead_body = _subtree_wrenches(tree, poses, ad_inv, dead, follower)
    if not want_jacobian:
        return _load_without_jacobian(tree, omega, d_omega, coef_c, wrench, n), np.zeros((n, n))
    load = np.zeros(n)
    for s in range(1, tree.parent.size):
        lo, hi = tree.col_lo[s], tree.col_hi[s]
        _gemv(load[lo:hi], s_vec[s, :, lo:hi], wrench[s], 1.0, True)
    jac, reach = _body_jacobians(tree, ad_inv, s_vec)
    d_wrench = _subtree_wrench_derivatives(tree, ad_inv, s_vec, jac, reach, dead, dead_body,
                                           wrench)
    d_load = _load_jacobian(tree, omega, d_omega, coef_c, coef_d, ad_powers, s_vec, wrench,
                            d_wrench)
    return load, d_load


@njit(cache=True, fastmath=True, error_model='numpy')
def generalized_loads_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                             q, base, dead, follower):
    """
    Return Q_e (eq. 15) of each of k load cases, dead and follower (k, S, 6): (k, n).

    One forward pass serves every case; each case's backward pass is that of
    ``generalized_load_kernel`` without the Jacobian, so row i equals its Q_e of case i.
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    n = q.size
    poses, omega, d_omega, ad_inv, coef_c, _, _, _ = _forward(tree, q, base, False)
    loads = np.zeros((dead.shape[0], n))
    for k in range(dead.shape[0]):
        wrench, _ = _subtree_wrenches(tree, poses, ad_inv, dead[k], follower[k])
        loads[k] = _load_without_jacobian(tree, omega, d_omega, coef_c, wrench, n)
    return loads


@njit(cache=True, fastmath=True, error_model='numpy')
def station_jacobians_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi,
                             q, base):
    """Return the poses (S, 4, 4) and body Jacobians (S, 6, n) of every station (eq. 9)."""
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    poses, _, _, ad_inv, _, _, _, s_vec = _forward(tree, q, base, True)
    return poses, _body_jacobians(tree, ad_inv, s_vec)[0]
