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
that the two agree): the same scaling, the same null space (an SVD, with scipy's
``null_space`` rank cutoff), the same symmetry test as ``np.allclose`` and the same surface
fibres, with numpy's NaN propagation in the minima and maxima.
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
        _, s, vh = np.linalg.svd(constraints)
        tol = s.max() * (EPS * max(m, n))
        rank = 0
        for value in s:
            rank += value > tol
        basis = np.ascontiguousarray(vh[rank:].T)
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
