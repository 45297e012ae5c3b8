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
Compiled equilibrium checks (numba): the arithmetic of ``checks``, in one call each.

The numpy versions in ``checks`` stay the reference and the fallback (test_checks checks
that the two agree): the same scaling, the same null space (scipy's ``null_space`` rank
cutoff; its basis from a Householder QR where full rank is certain, else from an SVD as
numpy's: any orthonormal basis of it gives M the same eigenvalues), the same symmetry test
as ``np.allclose`` and the same surface fibres, with numpy's NaN propagation in the minima
and maxima.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EPS = np.finfo(np.float64).eps


@njit(cache=True, error_model='numpy')
def reduced_tangent_kernel(jac, stiffness, n):
    """
    Return (M, symmetric, smallest) of the stability check (``checks.reduced_tangent``).

    M = Z^T D^-1/2 H D^-1/2 Z, (n - rank, n - rank); ``jac``: the residual's Jacobian,
    (n + m, n + m); ``stiffness``: K, (n, n). ``symmetric`` as ``np.allclose(M, M.T,
    rtol=1e-9, atol=1e-12 max|M|)``; then ``smallest`` is the least eigenvalue of
    (M + M^T) / 2, else (or for an empty M) NaN.
    """
    m = jac.shape[0] - n
    scale = np.empty(n)
    for i in range(n):
        scale[i] = 1.0 / np.sqrt(np.abs(stiffness[i, i]))
    tangent = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            tangent[i, j] = scale[i] * jac[i, j] * scale[j]
    if m == 0:
        basis = np.eye(n)
    else:
        constraints = np.empty((m, n))
        for i in range(m):
            for j in range(n):
                constraints[i, j] = jac[n + i, j] * scale[j]
        basis, certain = _householder_null_space(constraints)
        if not certain:
            basis = _svd_null_space(constraints)
    reduced = np.dot(np.dot(basis.T, tangent), basis)
    k = reduced.shape[0]
    if k == 0:
        return reduced, True, np.nan
    atol = 1e-12 * np.abs(reduced).max()
    for i in range(k):
        for j in range(k):
            if not np.abs(reduced[i, j] - reduced[j, i]) <= atol + 1e-9 * np.abs(reduced[j, i]):
                return reduced, False, np.nan
    return reduced, True, np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0]


@njit(cache=True, error_model='numpy')
def _svd_null_space(constraints):
    """Return an orthonormal basis of null(constraints) as scipy's ``null_space`` does."""
    m, n = constraints.shape
    _, s, vh = np.linalg.svd(constraints)
    tol = s.max() * (EPS * max(m, n))
    rank = 0
    for value in s:
        rank += value > tol
    return np.ascontiguousarray(vh[rank:].T)


@njit(cache=True, error_model='numpy')
def _householder_null_space(constraints):
    """
    Return (Z, certain): Z (n, n - m) an orthonormal basis of null(C), C (m, n), from its QR.

    C^T = Q R by Householder reflections; Z is Q's last n - m columns. ``certain`` when C has
    full rank m by ``null_space``'s cutoff: sigma_min >= 1 / |R^-1|_F > |R|_F eps max(m, n)
    >= the cutoff (a rank certificate without an SVD); else Z is not to be used.
    """
    m, n = constraints.shape
    if m >= n:
        return np.zeros((n, 0)), False
    a = constraints.copy()      # row k: C's row k, then (R^T)'s row k in its first m entries
    v = np.zeros((m, n))        # the reflectors I - tau_k v_k v_k^T
    tau = np.zeros(m)
    for k in range(m):
        alpha, tail = a[k, k], 0.0
        for i in range(k + 1, n):
            tail += a[k, i] * a[k, i]
        v[k, k] = 1.0
        if tail == 0.0:
            continue
        beta = -np.copysign(np.sqrt(alpha * alpha + tail), alpha)
        tau[k] = (beta - alpha) / beta
        for i in range(k + 1, n):
            v[k, i] = a[k, i] / (alpha - beta)
            a[k, i] = 0.0
        a[k, k] = beta
        for j in range(k + 1, m):
            dot = 0.0
            for i in range(k, n):
                dot += v[k, i] * a[j, i]
            for i in range(k, n):
                a[j, i] -= tau[k] * dot * v[k, i]
    # The certificate, on L = R^T (lower triangular): |L|_F and |L^-1|_F.
    inverse = np.zeros((m, m))
    norm = 0.0
    for i in range(m):
        if a[i, i] == 0.0:
            return np.zeros((n, 0)), False
        inverse[i, i] = 1.0 / a[i, i]
        for j in range(i):
            dot = 0.0
            for k in range(j, i):
                dot += a[i, k] * inverse[k, j]
            inverse[i, j] = -dot / a[i, i]
        for j in range(i + 1):
            norm += a[i, j] * a[i, j]
    inverse_norm = np.sqrt(np.sum(inverse * inverse))
    if not 1.0 / inverse_norm > np.sqrt(norm) * (EPS * max(m, n)):
        return np.zeros((n, 0)), False
    # Z = H_0 ... H_{m-1} [0; I], the reflectors applied last to first.
    z = np.zeros((n, n - m))
    for c in range(n - m):
        z[m + c, c] = 1.0
    w = np.empty(n - m)
    for k in range(m - 1, -1, -1):
        w[:] = 0.0
        for i in range(k, n):
            for c in range(n - m):
                w[c] += v[k, i] * z[i, c]
        for i in range(k, n):
            for c in range(n - m):
                z[i, c] -= tau[k] * v[k, i] * w[c]
    return z, True


@njit(cache=True, error_model='numpy', inline='always')
def _min(a, b):
    """Return min(a, b), NaN if either is (as np.minimum)."""
    return a if a < b or a != a else b


@njit(cache=True, error_model='numpy', inline='always')
def _max(a, b):
    """Return max(a, b), NaN if either is (as np.maximum)."""
    return a if a > b or a != a else b


@njit(cache=True, error_model='numpy')
def surface_extremes_kernel(xi, starts, radius, cos, sin):
    """
    Return, per link, whether an outer fibre inverts, where first, and the largest strain.

    ``xi``: strains (N, 6) at the samples, link l's rows starts[l]:starts[l + 1], of outer
    radius radius[l]; a fibre at d = r (0, cos a, sin a) stretches by nu + omega x d. Out:
    whether some sample's least (nu + omega x d) . e1 is <= 0, the row (from the link's
    first) of the sample with the least of those (numpy's argmin: the first, or the first
    NaN), and the largest |nu + omega x d| - 1| (NaN if any is).
    """
    links = starts.size - 1
    inverted = np.zeros(links, dtype=np.bool_)
    where = np.zeros(links, dtype=np.int64)
    strain = np.empty(links)
    for link in range(links):
        r = radius[link]
        best, worst = np.inf, -np.inf
        for row in range(starts[link], starts[link + 1]):
            w0, w1, w2 = xi[row, 0], xi[row, 1], xi[row, 2]
            v0, v1, v2 = xi[row, 3], xi[row, 4], xi[row, 5]
            lowest = np.inf
            for a in range(cos.size):
                dy, dz = r * cos[a], r * sin[a]
                axial = v0 + w1 * dz - w2 * dy
                lateral_y = v1 - w0 * dz
                lateral_z = v2 + w0 * dy
                lowest = _min(axial, lowest)
                stretch = np.sqrt(axial * axial + lateral_y * lateral_y + lateral_z * lateral_z)
                worst = _max(np.abs(stretch - 1.0), worst)
            inverted[link] |= lowest <= 0.0
            if lowest < best or (lowest != lowest and best == best):
                best, where[link] = lowest, row - starts[link]
        strain[link] = worst
    return inverted, where, strain
