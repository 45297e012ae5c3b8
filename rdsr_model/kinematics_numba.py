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
recursions run step by step (forward J_s = Ad_{exp(-Omega_s)} J_parent + S_s,
backward W_parent += Ad_{exp(-Omega_s)}^T W_s), which is cheapest compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .lie import _EXP_SERIES, _TANGENT_SERIES, SERIES_THRESHOLD

_TANGENT = np.ascontiguousarray(_TANGENT_SERIES)
_EXP = np.ascontiguousarray(_EXP_SERIES)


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
def _exp(xi):
    t2 = xi[0] ** 2 + xi[1] ** 2 + xi[2] ** 2
    theta = np.sqrt(t2)
    if theta < SERIES_THRESHOLD:
        a, b, c = _series(_EXP, 0, t2), _series(_EXP, 1, t2), _series(_EXP, 2, t2)
    else:
        s = np.sin(theta)
        a, b, c = s / theta, (1.0 - np.cos(theta)) / t2, (theta - s) / (t2 * theta)
    w = np.zeros((3, 3))
    _skew(xi, w, 0, 0)
    w2 = np.zeros((3, 3))
    _gemm(w2, w, w, 1.0, False)
    g = np.zeros((4, 4))
    for i in range(3):
        for j in range(3):
            g[i, j] = a * w[i, j] + b * w2[i, j]
            g[i, 3] += (b * w[i, j] + c * w2[i, j]) * xi[3 + j]
        g[i, i] += 1.0
        g[i, 3] += xi[3 + i]
    g[3, 3] = 1.0
    return g


@njit(cache=True, fastmath=True, error_model='numpy')
def _adjoint_inverse(g):
    """[[R^T, 0], [-R^T p~, R^T]]."""
    out = np.zeros((6, 6))
    p = np.zeros((3, 3))
    _skew(g[:3, 3], p, 0, 0)
    for i in range(3):
        for j in range(3):
            out[i, j] = g[j, i]
            out[3 + i, 3 + j] = g[j, i]
            acc = 0.0
            for k in range(3):
                acc += g[k, i] * p[k, j]
            out[3 + i, j] = -acc
    return out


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
def _magnus(s, phi1, phi2, half, comm, rest, lo, hi, q, xi1, xi2, omega):
    """Set xi1, xi2 (strains at the collocation points) and omega (Zanna) of step s."""
    xi1[:] = rest[s]
    xi2[:] = rest[s]
    _gemv(xi1, phi1[s, :, lo:hi], q[lo:hi], 1.0, False)
    _gemv(xi2, phi2[s, :, lo:hi], q[lo:hi], 1.0, False)
    for i in range(6):
        omega[i] = half[s] * (xi1[i] + xi2[i])
    if comm[s] != 0.0:
        _ad_apply(omega.reshape(6, 1), xi1, xi2.reshape(6, 1), comm[s])


@njit(cache=True, fastmath=True, error_model='numpy')
def station_poses_kernel(parent, phi1, phi2, half, comm, rest, col_lo, col_hi, q, base):
    """Return the pose at every station (eq. 4), without Jacobians."""
    n_st = parent.size
    poses = np.zeros((n_st, 4, 4))
    poses[0] = base
    xi1 = np.zeros(6)
    xi2 = np.zeros(6)
    omega = np.zeros(6)
    for s in range(1, n_st):
        _magnus(s, phi1, phi2, half, comm, rest, col_lo[s], col_hi[s], q, xi1, xi2, omega)
        _gemm(poses[s], poses[parent[s]], _exp(omega), 1.0, False)
    return poses


@njit(cache=True, fastmath=True, error_model='numpy')
def generalized_load_kernel(
    parent, phi1, phi2, half, comm, rest, col_lo, col_hi, q, base, dead, follower, want_jacobian
):
    """Q_e and dQ_e/dq; a step's basis is nonzero only in columns [col_lo, col_hi)."""
    n_st, n = parent.size, q.size
    adinv = np.zeros((n_st, 6, 6))
    svec = np.zeros((n_st, 6, n))
    dom = np.zeros((n_st, 6, n))
    omega = np.zeros((n_st, 6))
    coef_c = np.zeros((n_st, 5))
    coef_d = np.zeros((n_st, 5))
    powers = np.zeros((n_st, 5, 6, n))
    poses = np.zeros((n_st, 4, 4))
    poses[0] = base
    xi1 = np.zeros(6)
    xi2 = np.zeros(6)
    for s in range(1, n_st):
        lo, hi = col_lo[s], col_hi[s]
        p1, p2, ds = phi1[s, :, lo:hi], phi2[s, :, lo:hi], dom[s, :, lo:hi]
        _magnus(s, phi1, phi2, half, comm, rest, lo, hi, q, xi1, xi2, omega[s])
        for i in range(6):
            for j in range(hi - lo):
                ds[i, j] = half[s] * (p1[i, j] + p2[i, j])
        if comm[s] != 0.0:
            _ad_apply(ds, xi1, p2, comm[s])
            _ad_apply(ds, xi2, p1, -comm[s])
        g = _exp(omega[s])
        adinv[s] = _adjoint_inverse(g)
        _gemm(poses[s], poses[parent[s]], g, 1.0, False)
        theta = np.sqrt(omega[s, 0] ** 2 + omega[s, 1] ** 2 + omega[s, 2] ** 2)
        _tangent_coefficients(theta, coef_c[s], coef_d[s])
        if not want_jacobian:
            continue
        powers[s, 0, :, lo:hi] = ds
        for r in range(1, 5):
            _ad_apply(powers[s, r, :, lo:hi], omega[s], powers[s, r - 1, :, lo:hi], 1.0)
        for m in range(5):
            cm = coef_c[s, m]
            for i in range(6):
                for j in range(lo, hi):
                    svec[s, i, j] += cm * powers[s, m, i, j]

    dead_body = np.zeros((n_st, 6))
    for s in range(n_st):
        rot = poses[s, :3, :3]
        _gemv(dead_body[s, :3], rot, dead[s, :3], 1.0, True)
        _gemv(dead_body[s, 3:], rot, dead[s, 3:], 1.0, True)
    wrench = follower + dead_body
    for s in range(n_st - 1, 0, -1):
        _gemv(wrench[parent[s]], adinv[s], wrench[s], 1.0, True)
    load = np.zeros(n)
    d_load = np.zeros((n, n))
    if not want_jacobian:
        # Q_e = sum_s dOmega_s^T (T_s^T W_s), with T^T W = sum_m c_m (ad^T)^m W.
        dual = np.zeros(6)
        nxt = np.zeros(6)
        tw = np.zeros(6)
        for s in range(1, n_st):
            lo, hi = col_lo[s], col_hi[s]
            if hi == lo:
                continue
            dual[:] = wrench[s]
            tw[:] = 0.0
            for m in range(5):
                for i in range(6):
                    tw[i] += coef_c[s, m] * dual[i]
                if m < 4:
                    _ad_transpose_vector(nxt, omega[s], dual)
                    dual[:] = nxt
            _gemv(load[lo:hi], dom[s, :, lo:hi], tw, 1.0, True)
        return load, d_load
    for s in range(1, n_st):
        lo, hi = col_lo[s], col_hi[s]
        _gemv(load[lo:hi], svec[s, :, lo:hi], wrench[s], 1.0, True)

    # J_s is nonzero only in the columns of s and its ancestors: [0, reach[s]).
    reach = np.zeros(n_st, dtype=np.int64)
    jac = np.zeros((n_st, 6, n))
    for s in range(1, n_st):
        reach[s] = max(reach[parent[s]], col_hi[s])
        jac[s] = svec[s]
        _gemm(jac[s, :, : reach[s]], adinv[s], jac[parent[s], :, : reach[s]], 1.0, False)
    d_wrench = np.zeros((n_st, 6, n))
    for s in range(n_st):
        if (
            dead[s, 0] == 0.0
            and dead[s, 1] == 0.0
            and dead[s, 2] == 0.0
            and dead[s, 3] == 0.0
            and dead[s, 4] == 0.0
            and dead[s, 5] == 0.0
        ):
            continue
        # d(R^T f)/dq = (R^T f)~ omega_J, and likewise for the moment.
        ang = jac[s, :3, : reach[s]]
        for c in range(reach[s]):
            _cross_into(d_wrench[s], 0, dead_body[s], 0, ang, c, 1.0)
            _cross_into(d_wrench[s], 3, dead_body[s], 3, ang, c, 1.0)
    tmp = np.zeros((6, n))
    for s in range(n_st - 1, 0, -1):
        lo, hi = col_lo[s], col_hi[s]
        tmp[:] = d_wrench[s]
        _coad_apply(tmp[:, lo:hi], wrench[s], svec[s, :, lo:hi], -1.0)
        _gemm(d_wrench[parent[s]], adinv[s], tmp, 1.0, True)

    duals = np.zeros((5, 6))
    grad = np.zeros((6, n))
    z = np.zeros((6, n))
    tw = np.zeros(6)
    m1 = np.zeros((6, n))
    cross = np.zeros((n, n))
    for s in range(1, n_st):
        lo, hi = col_lo[s], col_hi[s]
        if hi == lo:
            continue
        w = hi - lo
        ds = dom[s, :, lo:hi]
        _gemm(d_load[lo:hi], svec[s, :, lo:hi], d_wrench[s], 1.0, True)
        # Gradient of W^T T(Omega) dOmega_j through theta and the powers of ad.
        duals[0] = wrench[s]
        for m in range(1, 5):
            _ad_transpose_vector(duals[m], omega[s], duals[m - 1])
        gs = grad[:, :w]
        gs[:] = 0.0
        for m in range(1, 5):
            for j in range(w):
                acc = 0.0
                for i in range(6):
                    acc += duals[m, i] * ds[i, j]
                for i in range(3):
                    gs[i, j] += coef_d[s, m] * acc * omega[s, i]
        zs = z[:, :w]
        for ell in range(4):
            zs[:] = 0.0
            for r in range(4 - ell):
                cr = coef_c[s, r + ell + 1]
                for i in range(6):
                    for j in range(w):
                        zs[i, j] += cr * powers[s, r, i, lo + j]
            _coad_apply(gs, duals[ell], zs, -1.0)
        _gemm(d_load[lo:hi, lo:hi], gs, ds, 1.0, True)
        # T^T W contracted with the Zanna commutator's second derivative.
        if comm[s] != 0.0:
            tw[:] = 0.0
            for m in range(5):
                tw += coef_c[s, m] * duals[m]
            ms = m1[:, :w]
            ms[:] = 0.0
            _coad_apply(ms, tw, phi1[s, :, lo:hi], 1.0)
            cs = cross[:w, :w]
            cs[:] = 0.0
            _gemm(cs, ms, phi2[s, :, lo:hi], comm[s], True)
            for i in range(w):
                for j in range(w):
                    d_load[lo + i, lo + j] += cs[i, j] + cs[j, i]
    return load, d_load
