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
lo:lo+width only (eqs. 14, 16-17): v = A q + v*, t = v / |v|, dl_k/dq += w A^T t and
l_k += w (|v| - 1) from the rest length, |v| - 1 = (2 u_x + |u|^2) / (|v| + 1), u = A q:
exactly the rest length at q = 0, and no cancellation near it.

The Hessian term of a point is c A^T (I - t t^T) A, c = u_k w / |v|. With A = S Phi,
S = [-d~ | I] acting on xi = (omega, nu), and I - t t^T = e1 e1^T + e2 e2^T (e1, e2, t
orthonormal), the points of one link at one abscissa (a location: one Phi, a point per
rod) add up to Phi^T N Phi, N = sum c (s1 s1^T + s2 s2^T) (6, 6), s = S^T e = (d x e, e).
Every coordinate is one strain's mode (one nonzero row of Phi, ``strain_of``), so
(Phi^T N Phi)_ij = phi_i N[strain_i, strain_j] phi_j: a location costs its link's columns
squared once, whatever its number of rods. Only the upper triangle is summed, then
mirrored. With A one row (v along x) l is affine in q and the Hessian zero.

The arguments are packed so that a call wraps few arrays. The kernels allocate nothing
but the Hessian's three small work arrays; their outputs come in zeroed:

- ``points`` (P, 4) int: the point's path, its link's first column lo and width, and 1 if
  it is its location's last point (the points sorted by link, location, path);
- ``table`` (P, 1 + R W + 3 + W) float: the point's weight, A (R, W) row-major on its
  link's columns (R = 1, v's x alone, or 3; W the widest link; zero-padded), the offset d
  and the nonzero of each column of Phi;
- ``scratch`` (P, 4) float, the path set's buffer: |v| and t (R parts) per point, written
  by the length kernels and read by ``force_hessian_kernel``;
- ``strain_of`` (n,) int: the row of Phi (the strain) of each coordinate.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .fastmath import FASTMATH


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _row(table, p, r, width, used):
    """Return row r of the point's A, on its link's columns (a view)."""
    start = 1 + r * width
    return table[p, start:start + used]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _tangent(q, table, p, lo, used, rows, width, scratch):
    """Set scratch[p] to |v| and t = v / |v|, v = A q + v*; return |v| - 1."""
    q_link = q[lo:lo + used]        # views: the loops index from 0, vectorised
    excess = 0.0                    # |v|^2 - 1 = 2 u_x + |u|^2, u = A q
    for r in range(rows):
        a = _row(table, p, r, width, used)
        u = 0.0
        for c in range(used):
            u += a[c] * q_link[c]
        scratch[p, 1 + r] = u
        excess += (2.0 + u) * u if r == 0 else u * u
    norm = np.sqrt(1.0 + excess)
    scratch[p, 0] = norm
    scratch[p, 1] += 1.0
    for r in range(rows):
        scratch[p, 1 + r] /= norm
    return excess / (norm + 1.0)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def lengths_kernel(q, points, table, rows, width, scratch, rest, lengths):
    """Set ``lengths`` (npaths,) to rest + the integrals of |v| - 1; fill ``scratch``."""
    for p in range(points.shape[0]):
        stretch = _tangent(q, table, p, points[p, 1], points[p, 2], rows, width, scratch)
        lengths[points[p, 0]] += table[p, 0] * stretch
    lengths += rest                 # last: the small sums rounded once


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def lengths_and_jacobian_kernel(q, points, table, rows, width, scratch, rest, lengths,
                                jacobian):
    """Set ``lengths`` as ``lengths_kernel`` does; add the integrals of A^T t to ``jacobian``."""
    for p in range(points.shape[0]):
        k, lo, used = points[p, 0], points[p, 1], points[p, 2]
        weight = table[p, 0]
        lengths[k] += weight * _tangent(q, table, p, lo, used, rows, width, scratch)
        out = jacobian[k][lo:lo + used]     # a contiguous view (vectorised)
        for r in range(rows):
            f = weight * scratch[p, 1 + r]
            a = _row(table, p, r, width, used)
            for c in range(used):
                out[c] += f * a[c]
    lengths += rest


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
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


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _add_outer(strain, s, c, d0, d1, d2, e0, e1, e2):
    """Add c s s^T to ``strain`` (6, 6), s = S^T e = (d x e, e); s (6,) is scratch."""
    s[0], s[1], s[2] = d1 * e2 - d2 * e1, d2 * e0 - d0 * e2, d0 * e1 - d1 * e0
    s[3], s[4], s[5] = e0, e1, e2
    for a in range(6):
        ca = c * s[a]
        for b in range(6):
            strain[a, b] += ca * s[b]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def force_hessian_kernel(forces, points, table, rows, width, scratch, strain_of, hessian):
    """Add sum_k u_k d^2 l_k / dq^2 to ``hessian`` (n, n), from ``scratch``."""
    if rows == 1:
        return                      # l affine in q
    offset_at, modes_at = 1 + rows * width, 4 + rows * width
    strain = np.zeros((6, 6))       # N of the location
    spread = np.empty((6, width))   # N[:, the strain of column j] phi_j
    s = np.empty(6)
    for p in range(points.shape[0]):
        c = forces[points[p, 0]] * table[p, 0] / scratch[p, 0]
        if c != 0.0:                # else a free rod's point
            d0, d1, d2 = table[p, offset_at], table[p, offset_at + 1], table[p, offset_at + 2]
            e = _normal_pair(scratch[p, 1], scratch[p, 2], scratch[p, 3])
            _add_outer(strain, s, c, d0, d1, d2, e[0], e[1], e[2])
            _add_outer(strain, s, c, d0, d1, d2, e[3], e[4], e[5])
        if points[p, 3] == 0:
            continue                # more points at this location
        lo, used = points[p, 1], points[p, 2]
        phi = table[p, modes_at:modes_at + used]
        strains = strain_of[lo:lo + used]
        for a in range(6):
            for j in range(used):
                spread[a, j] = strain[a, strains[j]] * phi[j]
        for i in range(used):       # the upper triangle, by contiguous rows (vectorised)
            f, z = phi[i], spread[strains[i], i:used]
            out = hessian[lo + i][lo + i:lo + used]
            for j in range(used - i):
                out[j] += f * z[j]
        strain[:] = 0.0
    n = hessian.shape[0]
    for i in range(n):
        for j in range(i):
            hessian[i, j] = hessian[j, i]
