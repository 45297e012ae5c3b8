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
Compiled residual of the statics and the warm solve from a factorisation (numba).

The residual is ``StaticsProblem.residual``'s, eq. (12) with the length rows (16)-(17), in
one call:

    r_q = K q + B(q) u - s Q_e(q),     r_l = l(q) - l_cmd (1 + c u),

l and B = dl/dq from the rod paths' kernel (actuation_numba), Q_e from the load kernel
(kinematics_numba), c = 1 / EA of each actuated rod where the rods are axial springs, else 0.
The numpy ``StaticsProblem.assemble`` stays the reference; test_statics_numba checks the two
agree.

``warm_solve_kernel`` is the solver's warm start (solver.py) run whole: the tangent
predictor from a factorisation of R J0 C, then Broyden steps on it (Kelley's form, the
steps alone stored), every residual evaluated here, at a load scale s. It gives up, for the
Python solver to go on from its last iterate, where that solver would refresh J: a step
that is damped, or contracts |R r|_inf by less than ``refresh_ratio``, or a Broyden
denominator below ``guard``. Cold solves run on it too: the command met without loads from
rest (s = 0, on J at rest), then the load path's first corrector (s = 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .actuation_numba import force_hessian_kernel, lengths_and_jacobian_kernel
from .fastmath import FASTMATH
from .kinematics_numba import generalized_load_kernel, load_only, StationArrays

CONVERGED, GAVE_UP, NOT_FINITE = 0, 1, 2     # warm_solve_kernel's outcomes
WARM_STEPS = 40     # the most Broyden steps the compiled warm solve takes


def solver_workspace(rods: int, n: int, size: int) -> tuple[np.ndarray, ...]:
    """
    Return the residual's and warm solve's work arrays: made once, so a call makes none.

    The rod lengths, their Jacobian and Q_e; the Broyden steps; three vectors.
    """
    return (np.zeros(rods), np.zeros((rods, n)), np.zeros(n), np.zeros((WARM_STEPS + 1, size)),
            np.zeros((3, size)))


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _residual(tree, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small,
              frame, stiffness, points, table, rows, width, path_scratch, rest, active,
              compliance, path_lengths, path_jacobian, load, x, lengths, load_scale, with_loads,
              r):
    """Set r = r(x) (module docstring); path_* and load are scratch."""
    n = stiffness.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += stiffness[i, j] * x[j]
        r[i] = acc
    if active.size:
        path_lengths[:] = 0.0
        path_jacobian[:] = 0.0
        lengths_and_jacobian_kernel(x[:n], points, table, rows, width, path_scratch, rest,
                                    path_lengths, path_jacobian)
        for i in range(active.size):
            k = active[i]
            r[n + i] = path_lengths[k] - lengths[i] * (1.0 + compliance[i] * x[n + i])
            for j in range(n):
                r[j] += x[n + i] * path_jacobian[k, j]
    if with_loads and load_scale != 0.0:
        load_only(tree, x[:n], base, dead, follower, poses, ad_inv, coef, vec6, wide,
                  ad_powers, small, frame, load)
        for i in range(n):
            r[i] -= load_scale * load[i]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def residual_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi, base,
                    dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small, frame,
                    stiffness, points, table, rows, width, path_scratch, path_rest, active,
                    compliance, path_lengths, path_jacobian, load, steps, vectors, x, lengths,
                    load_scale, with_loads, r):
    """
    Set r to the residual at x (module docstring).

    The tree's arrays come one by one, then the work arrays (``solver_workspace``'s last).
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    _residual(tree, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small,
              frame, stiffness, points, table, rows, width, path_scratch, path_rest, active,
              compliance, path_lengths, path_jacobian, load, x, lengths, load_scale, with_loads,
              r)


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def jacobian_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi, base,
                    dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small, frame,
                    stiffness, points, table, rows, width, path_scratch, path_rest, active,
                    compliance, path_lengths, path_jacobian, load, steps, vectors, scratch,
                    transposed, reach, strain_of, forces, hessian, d_load, x, lengths, load_scale,
                    with_loads, r, jac):
    """
    Set r and J = [[K + d(B u)/dq - s dQ_e/dq, B], [B^T, -diag(l_cmd c)]] at x (``assemble``).

    The residual's arguments, then the load Jacobian's work arrays (the tree's ``workspace``
    past the residual's), the rod paths' ``strain_of``, and buffers for the rod forces (all
    rods), d(B u)/dq and dQ_e/dq. dQ_e is linear in the loads: s dQ_e(F) = dQ_e(s F).
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    n, size = stiffness.shape[0], x.size
    # r without the loads; it leaves l, B and the paths' scratch of x for J.
    _residual(tree, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small,
              frame, stiffness, points, table, rows, width, path_scratch, path_rest, active,
              compliance, path_lengths, path_jacobian, load, x, lengths, load_scale, False, r)
    for i in range(size):
        for j in range(size):
            jac[i, j] = stiffness[i, j] if i < n and j < n else 0.0
    if active.size:
        forces[:] = 0.0
        for i in range(active.size):
            k = active[i]
            forces[k] = x[n + i]
            for j in range(n):
                jac[j, n + i] = path_jacobian[k, j]
                jac[n + i, j] = path_jacobian[k, j]
            jac[n + i, n + i] = -lengths[i] * compliance[i]
        hessian[:] = 0.0
        force_hessian_kernel(forces, points, table, rows, width, path_scratch, strain_of,
                             hessian)
        for i in range(n):
            for j in range(n):
                jac[i, j] += hessian[i, j]
    if with_loads and load_scale != 0.0:
        generalized_load_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo,
                                col_hi, x[:n], base, dead, follower, True, poses, ad_inv, coef,
                                vec6, wide, ad_powers, small, frame, scratch, transposed, reach,
                                load, d_load)
        for i in range(n):
            r[i] -= load_scale * load[i]
            for j in range(n):
                jac[i, j] -= load_scale * d_load[i, j]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _lu_solve(lu, piv, b):
    """Solve (P L U) y = b in place, from LAPACK's getrf factors (0-based pivots)."""
    m = b.size
    for i in range(m):
        j = piv[i]
        if j != i:
            b[i], b[j] = b[j], b[i]
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= lu[i, k] * b[k]
        b[i] = acc
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, m):
            acc -= lu[i, k] * b[k]
        b[i] = acc / lu[i, i]


@njit(cache=True, fastmath=FASTMATH, error_model='numpy', inline='always')
def _scaled_norm(r, row_scale):
    """Return |R r|_inf; nan if any entry is."""
    out = 0.0
    for i in range(r.size):
        v = abs(r[i]) / row_scale[i]
        if np.isnan(v):
            return v
        out = max(out, v)
    return out


@njit(cache=True, fastmath=FASTMATH, error_model='numpy')
def warm_solve_kernel(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi, base,
                      dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small, frame,
                      stiffness, points, table, rows, width, path_scratch, path_rest, active,
                      compliance, path_lengths, path_jacobian, load, steps, vectors, with_loads,
                      load_scale,
                      x0, r0, lengths0, lengths, lu, piv, row_scale, col_scale, tolerance,
                      max_step, predictor_cap, max_iterations, refresh_ratio, guard, x, r,
                      predicted):
    """
    Solve r(x) = 0 at the command ``lengths`` from the solution x0 at ``lengths0``.

    r0 = r(x0) at lengths0 and (lu, piv) factor R J C near x0. The predictor x0 + dx, where
    (R J C) dx / C = -R (r0 shifted by the command change), then Broyden steps. Returns
    (outcome, residual evaluations, |R r|_inf) with x and r set to the last iterate and
    ``predicted`` to the predictor; a step that does not decrease |R r|_inf is undone, one
    that changes a coordinate of q by more than ``max_step`` is not taken, nor a predictor that
    changes one by more than ``predictor_cap`` (then none is evaluated, and x = x0).
    """
    tree = StationArrays(parent, phi1, phi2, half_length, commutator, rest, col_lo, col_hi)
    size, n, m = x0.size, stiffness.shape[0], active.size
    z, x_before, r_before = vectors[0], vectors[1], vectors[2]
    max_iterations = min(max_iterations, steps.shape[0] - 1)
    for i in range(size):
        z[i] = -r0[i] / row_scale[i]
    for i in range(m):
        z[n + i] = -(r0[n + i] + (lengths0[i] - lengths[i]) * (1.0 + compliance[i] * x0[n + i])
                     ) / row_scale[n + i]
    _lu_solve(lu, piv, z)
    for i in range(size):
        x[i] = x0[i] + col_scale[i] * z[i]
        predicted[i] = x[i]
    for i in range(n):
        if not abs(col_scale[i] * z[i]) <= predictor_cap:   # not evaluated: x0, r0 shifted
            for k in range(size):
                x[k] = x0[k]
                r[k] = r0[k]
            for k in range(m):
                r[n + k] += (lengths0[k] - lengths[k]) * (1.0 + compliance[k] * x0[n + k])
            return GAVE_UP, 0, _scaled_norm(r, row_scale)
    _residual(tree, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers, small,
              frame, stiffness, points, table, rows, width, path_scratch, path_rest, active,
              compliance, path_lengths, path_jacobian, load, x, lengths, load_scale, with_loads,
              r)
    norm = _scaled_norm(r, row_scale)
    evaluations = 1
    taken = 0
    while True:
        if not np.isfinite(norm):
            return NOT_FINITE, evaluations, norm
        if norm <= tolerance:
            return CONVERGED, evaluations, norm
        if evaluations > max_iterations:
            return GAVE_UP, evaluations, norm
        for i in range(size):
            z[i] = -r[i] / row_scale[i]
        _lu_solve(lu, piv, z)
        # Broyden: z += sigma_{j+1} (sigma_j . z) / |sigma_j|^2, then / (1 - sigma_n . z / ..)
        for j in range(taken - 1):
            dot = 0.0
            sq = 0.0
            for i in range(size):
                dot += steps[j, i] * z[i]
                sq += steps[j, i] * steps[j, i]
            for i in range(size):
                z[i] += steps[j + 1, i] * (dot / sq)
        if taken:
            dot = 0.0
            sq = 0.0
            for i in range(size):
                dot += steps[taken - 1, i] * z[i]
                sq += steps[taken - 1, i] * steps[taken - 1, i]
            denominator = 1.0 - dot / sq
            if not abs(denominator) > guard:
                return GAVE_UP, evaluations, norm
            for i in range(size):
                z[i] /= denominator
        for i in range(n):
            if not abs(col_scale[i] * z[i]) <= max_step:
                return GAVE_UP, evaluations, norm
        for i in range(size):
            steps[taken, i] = z[i]
            x_before[i], r_before[i] = x[i], r[i]
            x[i] += col_scale[i] * z[i]
        taken += 1
        _residual(tree, base, dead, follower, poses, ad_inv, coef, vec6, wide, ad_powers,
                  small, frame, stiffness, points, table, rows, width, path_scratch, path_rest,
                  active, compliance, path_lengths, path_jacobian, load, x, lengths, load_scale,
                  with_loads, r)
        evaluations += 1
        last, norm = norm, _scaled_norm(r, row_scale)
        if not norm < last:     # no decrease: back to the last iterate
            x[:] = x_before
            r[:] = r_before
            return GAVE_UP, evaluations, last
        if not norm <= refresh_ratio * last and not norm <= tolerance:
            return GAVE_UP, evaluations, norm
