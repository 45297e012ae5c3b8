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
cutoff; where full rank is certain, M from the Householder reflectors of a QR, without its
basis formed, else the basis from an SVD as numpy's: any orthonormal basis of it gives M the
same eigenvalues), the same symmetry test as ``np.allclose``, the same verdict from a
Cholesky factorisation and the same surface fibres, with numpy's NaN propagation in the
minima and maxima.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EPS = np.finfo(np.float64).eps


@njit(cache=True, error_model='numpy')
def reduced_tangent_kernel(jac, stiffness, n, shift):
    """
    Return (M, symmetric, above) of the stability check (``checks.reduced_tangent``).

    M = Z^T D^-1/2 H D^-1/2 Z, (n - rank, n - rank); ``jac``: the residual's Jacobian,
    (n + m, n + m); ``stiffness``: K, (n, n). ``symmetric`` as ``np.allclose(M, M.T,
    rtol=1e-9, atol=1e-12 max|M|)``; ``above``: whether the least eigenvalue of (M + M^T) / 2
    exceeds ``shift`` (``checks.eigenvalues_exceed``), True for an empty M, False if not
    ``symmetric`` (then the eigenvalues decide). Where C = dl/dq D^-1/2 has full rank for
    certain, M is (Q^T A Q)[m:, m:] from the reflectors of C^T = Q R
    (``_reflected_trailing_block``), with no Z formed; else Z is the SVD's.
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
        reduced = tangent
    else:
        constraints = np.empty((m, n))
        for i in range(m):
            for j in range(n):
                constraints[i, j] = jac[n + i, j] * scale[j]
        reflectors, tau, certain = _householder_reflectors(constraints)
        if certain:
            reduced = _reflected_trailing_block(tangent, reflectors, tau)
        else:
            basis = _svd_null_space(constraints)
            reduced = np.dot(np.dot(basis.T, tangent), basis)
    if reduced.size == 0:
        return reduced, True, True
    symmetric, above = _symmetric_and_above(reduced, shift)
    return reduced, symmetric, above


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
def _householder_reflectors(constraints):
    """
    Return (V, tau, certain): C^T = Q R, Q = H_0 ... H_{m-1}, H_k = I - tau_k v_k v_k^T.

    C (m, n), m < n; row k of V is v_k (zero before k, v_k[k] = 1), so Q's last n - m columns
    are an orthonormal basis of null(C). ``certain`` when C has full rank m by scipy
    ``null_space``'s cutoff: sigma_min >= 1 / |R^-1|_F > |R|_F eps max(m, n) >= the cutoff
    (a rank certificate without an SVD); else Q is not to be used.
    """
    m, n = constraints.shape
    v = np.zeros((m, n))
    tau = np.zeros(m)
    if m >= n:
        return v, tau, False
    a = constraints.copy()      # row k: C's row k, then (R^T)'s row k in its first m entries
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
            return v, tau, False
        inverse[i, i] = 1.0 / a[i, i]
        for j in range(i):
            dot = 0.0
            for k in range(j, i):
                dot += a[i, k] * inverse[k, j]
            inverse[i, j] = -dot / a[i, i]
        for j in range(i + 1):
            norm += a[i, j] * a[i, j]
    inverse_norm = np.sqrt(np.sum(inverse * inverse))
    return v, tau, bool(1.0 / inverse_norm > np.sqrt(norm) * (EPS * max(m, n)))


@njit(cache=True, error_model='numpy')
def _reflected_trailing_block(a, v, tau):
    """
    Return Z^T A Z = (Q^T A Q)[m:, m:], Q = H_0 ... H_{m-1} from ``_householder_reflectors``.

    Z is never formed. With Q = I - V^T T V (``_compact_wy``) and W = T V[:, m:], Z = Q[:, m:]
    = [0; I] - V^T W, so Z^T A = A[m:, :] - W^T (V A) and Z^T A Z = (Z^T A)[:, m:] - ((Z^T A)
    V^T) W: four products of inner dimension m or n, 2 m (2 n - m)^2 flops, against about
    4 m n (n - m) to form Z and 2 n (n - m) (2 n - m) for Z^T A Z.
    """
    m, n = v.shape
    w = np.dot(_compact_wy(v, tau), np.ascontiguousarray(v[:, m:]))
    half = np.dot(w.T, np.dot(v, a))
    for i in range(n - m):                  # Z^T A, in place
        for j in range(n):
            half[i, j] = a[m + i, j] - half[i, j]
    reduced = np.dot(np.dot(half, v.T), w)
    for i in range(n - m):                  # Z^T A Z, in place
        for j in range(n - m):
            reduced[i, j] = half[i, m + j] - reduced[i, j]
    return reduced


@njit(cache=True, error_model='numpy')
def _compact_wy(v, tau):
    """
    Return T, upper triangular (m, m), with H_0 ... H_{m-1} = I - V^T T V (compact WY form).

    H_k = I - tau_k v_k v_k^T, v_k row k of V. Column by column (LAPACK's ``dlarft``, forward):
    T[k, k] = tau_k, T[:k, k] = -tau_k T[:k, :k] V[:k] v_k (Schreiber & Van Loan, SIAM J. Sci.
    Stat. Comput. 10, 1989).
    """
    m, n = v.shape
    t = np.zeros((m, m))
    dots = np.empty(m)
    for k in range(m):
        t[k, k] = tau[k]
        for j in range(k):
            dots[j] = 0.0
            for i in range(k, n):             # v_k is zero before k
                dots[j] += v[j, i] * v[k, i]
        for j in range(k):
            s = 0.0
            for p in range(j, k):
                s += t[j, p] * dots[p]
            t[j, k] = -tau[k] * s
    return t


@njit(cache=True, error_model='numpy')
def _symmetric_and_above(reduced, shift):
    """
    Return (symmetric, above) for M (k, k), k > 0, C-contiguous.

    ``symmetric`` as ``np.allclose(M, M.T, rtol=1e-9, atol=1e-12 max|M|)``; ``above`` (False
    if not symmetric): whether S = (M + M^T) / 2 - shift I has a Cholesky factor S = L L^T,
    which it has iff every pivot is positive, iff S is positive definite, iff lambda_min > shift
    (a NaN pivot fails). L row by row (Cholesky-Banachiewicz): row i reads the pairs M[i, j],
    M[j, i], j <= i, which the symmetry test needs too; past a failed pivot only the test goes
    on.
    """
    k = reduced.shape[0]
    atol = 1e-12 * _largest_magnitude(reduced)
    factor = np.empty((k, k))
    inverse = np.empty(k)           # 1 / L[j, j]
    above = True
    for i in range(k):
        row = factor[i]
        for j in range(i + 1):
            a, b = reduced[i, j], reduced[j, i]
            gap = np.abs(a - b)
            if not (gap <= atol + 1e-9 * np.abs(b) and gap <= atol + 1e-9 * np.abs(a)):
                return False, False
            if above:
                other = factor[j]
                dot = 0.0
                for p in range(j):
                    dot += row[p] * other[p]
                s = 0.5 * (a + b) - dot
                if j < i:
                    row[j] = s * inverse[j]
                elif s - shift > 0.0:
                    row[i] = np.sqrt(s - shift)
                    inverse[i] = 1.0 / row[i]
                else:
                    above = False
    return True, above


@njit(cache=True, error_model='numpy')
def _largest_magnitude(a):
    """
    Return max |a_ij| of a C-contiguous a (NaNs skipped: their symmetry test fails anyway).

    Four running maxima, so that the comparisons do not wait on each other.
    """
    flat = a.reshape(a.size)
    m0 = m1 = m2 = m3 = 0.0
    whole = flat.size - flat.size % 4
    for i in range(0, whole, 4):
        x0, x1, x2, x3 = (np.abs(flat[i]), np.abs(flat[i + 1]), np.abs(flat[i + 2]),
                          np.abs(flat[i + 3]))
        m0 = x0 if x0 > m0 else m0
        m1 = x1 if x1 > m1 else m1
        m2 = x2 if x2 > m2 else m2
        m3 = x3 if x3 > m3 else m3
    for i in range(whole, flat.size):
        x = np.abs(flat[i])
        m0 = x if x > m0 else m0
    return max(max(m0, m1), max(m2, m3))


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
