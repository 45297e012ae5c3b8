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
Compiled kernels of ``actuation.PathSet`` (numba): l(q), B^T = dl/dq and d(B u)/dq.

Same mathematics as the numpy version, which stays the reference and the fallback;
test_actuation_numba checks that the two agree. Point by point, on its link's columns
lo:lo+width only (eqs. 14, 16-17): v = A q + v*, l_k += w |v|, t = v / |v| and
dl_k/dq += w A^T t. The Hessian term of a point is u_k w / |v| A^T (I - t t^T) A; with
I - t t^T = e1 e1^T + e2 e2^T (e1, e2, t orthonormal) it is the rank-two update
(A^T e1)(A^T e1)^T + (A^T e2)(A^T e2)^T, rank one where A has two rows and none with one
(then l is affine in q). Only the upper triangle is summed, then mirrored.

The arguments are packed so that a call wraps few arrays, and the kernels allocate
nothing (their outputs come in zeroed or, for l, holding the rigid parts):

- ``points`` (P, 3) int: the point's path, its link's first column lo and width;
- ``table`` (P, 1 + R W) float: the point's weight, then A (R, W) row-major on its
  link's columns, zero-padded (R the rows of A in use, the first being v's x, of
  v* = (1, 0, 0); W the widest link);
- ``scratch`` (P, 4 + 2 W) float, the path set's buffer: |v| and t (its R parts) per
  point, written by the length kernels and read by ``force_hessian_kernel``, which keeps
  A^T e1 and A^T e2 in the rest.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _row(table, p, r, width, used):
    """Return row r of the point's A, on its link's columns (a view)."""
    start = 1 + r * width
    return table[p, start:start + used]


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _tangent(q, table, p, lo, used, rows, width, scratch):
    """Set scratch[p] to |v| and t = v / |v|, v = A q + v*; return |v|."""
    q_link = q[lo:lo + used]        # views: the loops index from 0, vectorised
    total = 0.0
    for r in range(rows):
        a = _row(table, p, r, width, used)
        acc = 1.0 if r == 0 else 0.0
        for c in range(used):
            acc += a[c] * q_link[c]
        scratch[p, 1 + r] = acc
        total += acc * acc
    norm = np.sqrt(total)
    scratch[p, 0] = norm
    for r in range(rows):
        scratch[p, 1 + r] /= norm
    return norm


@njit(cache=True, fastmath=True, error_model='numpy')
def lengths_kernel(q, points, table, rows, width, scratch, lengths):
    """Add the integrals of |v| to ``lengths``, (npaths,); fill ``scratch``."""
    for p in range(points.shape[0]):
        norm = _tangent(q, table, p, points[p, 1], points[p, 2], rows, width, scratch)
        lengths[points[p, 0]] += table[p, 0] * norm


@njit(cache=True, fastmath=True, error_model='numpy')
def lengths_and_jacobian_kernel(q, points, table, rows, width, scratch, lengths, jacobian):
    """Add the integrals of |v| to ``lengths`` and of A^T t to ``jacobian`` (npaths, n)."""
    for p in range(points.shape[0]):
        k, lo, used = points[p, 0], points[p, 1], points[p, 2]
        weight = table[p, 0]
        lengths[k] += weight * _tangent(q, table, p, lo, used, rows, width, scratch)
        out = jacobian[k, lo:lo + used]
        for r in range(rows):
            f = weight * scratch[p, 1 + r]
            a = _row(table, p, r, width, used)
            for c in range(used):
                out[c] += f * a[c]


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _normal_pair(t0, t1, t2):
    """Return e1, e2 (6 numbers) with e1, e2, t orthonormal (t a unit 3-vector)."""
    # e1 = t x (the axis t is least along), normalised; e2 = t x e1
    a0, a1, a2 = abs(t0), abs(t1), abs(t2)
    if a0 <= a1 and a0 <= a2:
        x0, x1, x2 = 0.0, t2, -t1
    elif a1 <= a2:
        x0, x1, x2 = -t2, 0.0, t0
    else:
        x0, x1, x2 = t1, -t0, 0.0
    s = 1.0 / np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 * s, x1 * s, x2 * s
    return x0, x1, x2, t1 * x2 - t2 * x1, t2 * x0 - t0 * x2, t0 * x1 - t1 * x0


@njit(cache=True, fastmath=True, error_model='numpy', inline='always')
def _project(table, p, rows, width, used, e0, e1, e2, out):
    """Set out = A^T e (the point's link columns), e of the point's ``rows`` parts."""
    a0 = _row(table, p, 0, width, used)
    a1 = _row(table, p, 1, width, used)
    if rows == 2:
        for i in range(used):
            out[i] = e0 * a0[i] + e1 * a1[i]
    else:
        a2 = _row(table, p, 2, width, used)
        for i in range(used):
            out[i] = e0 * a0[i] + e1 * a1[i] + e2 * a2[i]


@njit(cache=True, fastmath=True, error_model='numpy')
def force_hessian_kernel(forces, points, table, rows, width, scratch, hessian):
    """Add sum_k u_k d^2 l_k / dq^2 to ``hessian`` (n, n), from ``scratch``."""
    if rows == 1:
        return                      # l affine in q (A is one row, along v*)
    for p in range(points.shape[0]):
        c = forces[points[p, 0]] * table[p, 0] / scratch[p, 0]
        if c == 0.0:
            continue                # a free rod's points
        lo, used = points[p, 1], points[p, 2]
        u, w = scratch[p, 4:4 + used], scratch[p, 4 + width:4 + width + used]
        if rows == 2:               # I - t t^T = e e^T, e = (-t_1, t_0): rank one
            _project(table, p, rows, width, used, -scratch[p, 2], scratch[p, 1], 0.0, u)
            w[:] = 0.0
        else:
            e = _normal_pair(scratch[p, 1], scratch[p, 2], scratch[p, 3])
            _project(table, p, rows, width, used, e[0], e[1], e[2], u)
            _project(table, p, rows, width, used, e[3], e[4], e[5], w)
        for i in range(used):       # the upper triangle, by contiguous rows (vectorised)
            ci, wi = c * u[i], c * w[i]
            out, u_rest, w_rest = hessian[lo + i, lo + i:lo + used], u[i:], w[i:]
            for j in range(used - i):
                out[j] += ci * u_rest[j] + wi * w_rest[j]
    n = hessian.shape[0]
    for i in range(n):
        for j in range(i):
            hessian[i, j] = hessian[j, i]
