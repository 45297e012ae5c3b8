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
Kinematics (1)-(9) and the generalized external load (15) with its q-derivative.

Poses are computed on a tree of stations: station 0 is the base; every other
station s is reached from ``parent[s]`` by one Magnus step over a piece of a
link. The main chain runs through the interval ends of every link; load points
and output samples that fall inside an interval branch off the interval's
start, so adding them never changes the chain.

Each step uses Zanna collocation with two points (4th order),
Omega = h/2 (xi_1 + xi_2) + sqrt(3) h^2/12 ad_{xi_1} xi_2,
or the midpoint (2nd order, Omega = h xi_mid). A rigid link is a step with a
zero basis, so Omega = h xi*. Then g_s = g_parent exp(Omega) and
J_s = Ad_{exp(-Omega)} J_parent + T(Omega) dOmega/dq.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from typing import Iterator

import numpy as np

from ..maths.lie import (
    TangentMap,
    ad,
    ad_transpose_wrench,
    adjoint,
    adjoint_inverse,
    exp_se3,
    skew,
)

REST_STRAIN = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
_NO_JACOBIAN = np.empty((0, 0))     # the kernel's d_load when it is not asked for


def _compiled_module():
    """Return the module of compiled kernels, or None without numba."""
    try:
        from . import kinematics_numba
    except ImportError:
        return None
    return kinematics_numba


_COMPILED = _compiled_module()
_KERNEL = None      # the load kernel in use: None runs the numpy version
_POSES_KERNEL = None


def compiled_available() -> bool:
    """Return whether the numba kernels can be used (numba is installed)."""
    return _COMPILED is not None


def using_compiled() -> bool:
    """Return whether the compiled kernels are in use now (``use_compiled``)."""
    return _KERNEL is not None


def use_compiled(enabled: bool) -> None:
    """
    Run on the compiled kernels (True) or the vectorised numpy code (False).

    The one switch of every compiled kernel: loads and poses here, and those that ask
    ``using_compiled`` (the rod paths, the statics residual and warm solve, the checks).
    The default is compiled when numba is present, unless RDSR_MODEL_NUMBA=0.
    """
    global _KERNEL, _POSES_KERNEL
    if enabled and not compiled_available():
        raise ValueError('use_compiled: numba is not installed (pip install .[fast])')
    _KERNEL, _POSES_KERNEL = ((_COMPILED.generalized_load_kernel, _COMPILED.station_poses_kernel)
                              if enabled else (None, None))


use_compiled(compiled_available() and os.environ.get('RDSR_MODEL_NUMBA', '1') != '0')


@contextmanager
def compiled_kernels(enabled: bool) -> Iterator[None]:
    """Run a block with the compiled kernels on or off, then restore the previous choice."""
    before = using_compiled()
    use_compiled(enabled)
    try:
        yield
    finally:
        use_compiled(before)


@dataclass(frozen=True)
class StationTree:
    """
    Steps of the tree; row s describes the step that ends at station s.

    Row 0 is the base: a zero step (identity), so that arrays index by station.
    """

    parent: np.ndarray  # (S,), parent[0] = 0
    phi1: np.ndarray  # (S, 6, n) basis at the first collocation point
    phi2: np.ndarray  # (S, 6, n) basis at the second collocation point
    half_length: np.ndarray  # (S,) h / 2
    commutator: np.ndarray  # (S,) sqrt(3) h^2 / 12 for 4th order, 0 for 2nd
    rest: np.ndarray  # (S, 6) rest strain xi* of the step
    subtree: np.ndarray  # (S, S) subtree[s, t] = 1 if t is s or below it
    col_lo: np.ndarray  # (S,) the step's basis is nonzero only in columns
    col_hi: np.ndarray  # (S,) [col_lo, col_hi)

    @property
    def size(self) -> int:
        """Return the number of stations, the base included."""
        return self.parent.size

    @cached_property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """Return the step arrays in the order the compiled kernels take them."""
        return (self.parent, self.phi1, self.phi2, self.half_length, self.commutator, self.rest,
                self.col_lo, self.col_hi)

    @cached_property
    def workspace(self):
        """
        Return the compiled kernels' work arrays, made once: a call allocates none.

        A ``kinematics_numba.Workspace``; the kernels take it spread, in its order. So one
        tree serves one thread at a time.
        """
        return _COMPILED.workspace(self.size, self.phi1.shape[2])

    @property
    def ancestors(self) -> np.ndarray:
        """ancestors[s, t] = 1 if t is s or above it (excluding the base)."""
        return self.subtree.T


class TreeBuilder:
    """Collects steps; ``step`` adds one from a parent station and returns its index."""

    def __init__(self, dof: int):
        self.dof = dof
        self.rows: list[tuple[int, np.ndarray, np.ndarray, float, float, np.ndarray]] = []
        zero = np.zeros((6, dof))
        self.rows.append((0, zero, zero, 0.0, 0.0, np.zeros(6)))

    def step(
        self,
        parent: int,
        phi1: np.ndarray,
        phi2: np.ndarray,
        length: float,
        fourth_order: bool,
        rest: np.ndarray = REST_STRAIN,
    ) -> int:
        """Add a Zanna step of ``length`` from station ``parent``; return the new station."""
        commutator = np.sqrt(3.0) * length**2 / 12.0 if fourth_order else 0.0
        self.rows.append((parent, phi1, phi2, 0.5 * length, commutator, rest))
        return len(self.rows) - 1

    def build(self) -> StationTree:
        """Freeze the rows into a StationTree, with each station's subtree."""
        parent, phi1, phi2, half, comm, rest = zip(*self.rows)
        subtree = np.eye(len(parent))
        for s in range(len(parent) - 1, 0, -1):
            subtree[parent[s]] += subtree[s]
        subtree[0] = 0.0
        phi1, phi2 = np.array(phi1), np.array(phi2)
        used = np.any((phi1 != 0.0) | (phi2 != 0.0), axis=1)
        lo = np.where(used.any(1), used.argmax(1), 0)
        hi = np.where(used.any(1), used.shape[1] - used[:, ::-1].argmax(1), 0)
        return StationTree(
            np.array(parent),
            phi1,
            phi2,
            np.array(half),
            np.array(comm),
            np.array(rest),
            subtree,
            lo,
            hi,
        )


@dataclass
class StepData:
    """Per-step quantities at a given q (rows indexed by station)."""

    omega: np.ndarray  # (S, 6)
    d_omega: np.ndarray  # (S, 6, n) dOmega/dq
    exp: np.ndarray  # (S, 4, 4)
    ad_inv: np.ndarray  # (S, 6, 6) Ad_{exp(-Omega)}
    s: np.ndarray  # (S, 6, n) T(Omega) dOmega/dq
    tangent: TangentMap


def evaluate_steps(tree: StationTree, q: np.ndarray, with_tangent: bool = True) -> StepData:
    """Omega, exp(Omega), and T(Omega) dOmega/dq of every step, all at once."""
    xi1 = tree.phi1 @ q + tree.rest
    xi2 = tree.phi2 @ q + tree.rest
    c = tree.commutator
    ad1, ad2 = ad(xi1), ad(xi2)
    omega = tree.half_length[:, None] * (xi1 + xi2) + c[:, None] * (ad1 @ xi2[..., None])[..., 0]
    g = exp_se3(omega)
    if not with_tangent:
        return StepData(omega, None, g, None, None, None)
    d_omega = tree.half_length[:, None, None] * (tree.phi1 + tree.phi2) + c[:, None, None] * (
        ad1 @ tree.phi2 - ad2 @ tree.phi1
    )
    tangent = TangentMap(omega)
    return StepData(omega, d_omega, g, adjoint_inverse(g), tangent.apply(d_omega), tangent)


def forward_poses(tree: StationTree, steps: StepData, base: np.ndarray) -> np.ndarray:
    """Return the pose g at every station (eq. 4)."""
    poses = np.empty((tree.size, 4, 4))
    poses[0] = base
    for s in range(1, tree.size):
        poses[s] = poses[tree.parent[s]] @ steps.exp[s]
    return poses


def _jacobians(
    tree: StationTree, steps: StepData, ad_g: np.ndarray, ad_g_inv: np.ndarray
) -> np.ndarray:
    """Body Jacobians from the spatial sum J_s = Ad_{g_s}^-1 sum_{t <= s} Ad_{g_t} S_t (eq. 9)."""
    return ad_g_inv @ np.tensordot(tree.ancestors, ad_g @ steps.s, 1)


def station_jacobians(
    tree: StationTree, q: np.ndarray, base: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses (S, 4, 4) and body-frame geometric Jacobians (S, 6, n) at every station."""
    steps = evaluate_steps(tree, q)
    poses = forward_poses(tree, steps, base)
    return poses, _jacobians(tree, steps, adjoint(poses), adjoint_inverse(poses))


def station_pose_jacobians(
    tree: StationTree, q: np.ndarray, base: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``station_jacobians``, compiled when the compiled kernels are in use."""
    if _POSES_KERNEL is None:
        return station_jacobians(tree, q, base)
    w = tree.workspace
    jac = np.empty((tree.size, 6, q.size))
    _COMPILED.station_jacobians_kernel(*tree.arrays, np.ascontiguousarray(q, dtype=float), base,
                                       w.poses, w.ad_inv, w.coef, w.vec6, w.wide, w.ad_powers,
                                       w.frame, w.reach, jac)
    return w.poses.copy(), jac


def station_poses(tree: StationTree, q: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Return the poses only, for output (no Jacobian); compiled when numba is present."""
    if _POSES_KERNEL is None:
        return forward_poses(tree, evaluate_steps(tree, q, with_tangent=False), base)
    return _POSES_KERNEL(*tree.arrays, np.ascontiguousarray(q, dtype=float), base)


def generalized_load(
    tree: StationTree,
    q: np.ndarray,
    base: np.ndarray,
    dead: np.ndarray,
    follower: np.ndarray,
    jacobian: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """
    Q_e = sum_s J_s^T F_s (eq. 15) and dQ_e/dq (None unless ``jacobian``).

    Runs the compiled kernel when it is in use (``use_compiled``; by default when numba is
    present), else the vectorised numpy version ``generalized_load_numpy``.
    """
    if _KERNEL is None:
        return generalized_load_numpy(tree, q, base, dead, follower, jacobian)
    load = np.empty(q.size)
    d_load = np.empty((q.size, q.size)) if jacobian else _NO_JACOBIAN
    _KERNEL(*tree.arrays, np.ascontiguousarray(q, dtype=float), base, dead, follower, jacobian,
            *tree.workspace, load, d_load)
    return load, (d_load if jacobian else None)


def generalized_loads(
    tree: StationTree, q: np.ndarray, base: np.ndarray, dead: np.ndarray, follower: np.ndarray
) -> np.ndarray:
    """
    Return Q_e (eq. 15) of k load cases at one q, dead and follower (k, S, 6): rows (k, n).

    Row i is ``generalized_load(tree, q, base, dead[i], follower[i], False)[0]``; compiled, the
    poses are computed once for all the cases.
    """
    if _KERNEL is None:
        return np.array([generalized_load_numpy(tree, q, base, d, f, False)[0]
                         for d, f in zip(dead, follower)]).reshape(len(dead), q.size)
    w = tree.workspace
    loads = np.empty((len(dead), q.size))
    _COMPILED.generalized_loads_kernel(*tree.arrays, np.ascontiguousarray(q, dtype=float), base,
                                       np.ascontiguousarray(dead, dtype=float),
                                       np.ascontiguousarray(follower, dtype=float), *w[:8],
                                       loads)
    return loads


def generalized_load_numpy(
    tree: StationTree,
    q: np.ndarray,
    base: np.ndarray,
    dead: np.ndarray,
    follower: np.ndarray,
    jacobian: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """
    Q_e = sum_s J_s^T F_s (eq. 15) and dQ_e/dq, vectorised over stations.

    dead: (S, 6) wrenches (moment, force) in base-frame axes about each station's
    point (dead loads, e.g. gravity); follower: (S, 6) wrenches in the station's
    body frame. With W_s = Ad_{g_s}^T sum_{t in subtree(s)} Ad_{g_t}^-T F_t, the
    wrench of the subtree at s in s's frame, Q_e = sum_s S_s^T W_s. Subtree and
    ancestor sums are matrix products with the tree's 0/1 matrices, so only the
    pose recursion is sequential.
    """
    steps = evaluate_steps(tree, q)
    poses = forward_poses(tree, steps, base)
    rot_t = np.swapaxes(poses[:, :3, :3], 1, 2)
    body = follower.copy()
    body += (rot_t[:, None] @ dead.reshape(-1, 2, 3, 1)).reshape(-1, 6)
    ad_g = adjoint(poses)
    ad_g_inv = adjoint_inverse(poses)
    ad_g_inv_t = np.swapaxes(ad_g_inv, 1, 2)
    spatial = (ad_g_inv_t @ body[..., None])[..., 0]
    wrench = (np.swapaxes(ad_g, 1, 2) @ (tree.subtree @ spatial)[..., None])[..., 0]
    load = steps.s.reshape(-1, steps.s.shape[2]).T @ wrench.reshape(-1)
    if not jacobian:
        return load, None

    jac = _jacobians(tree, steps, ad_g, ad_g_inv)
    # d(R^T f)/dq = (R^T f)~ omega_J for dead loads; follower loads are constant.
    dead_body = body - follower
    d_body = np.concatenate(
        [skew(dead_body[:, :3]) @ jac[:, :3], skew(dead_body[:, 3:]) @ jac[:, :3]], axis=1
    )
    moved = ad_g_inv_t @ (d_body - ad_transpose_wrench(body) @ jac)
    d_wrench = ad_transpose_wrench(wrench) @ jac + np.swapaxes(ad_g, 1, 2) @ np.tensordot(
        tree.subtree, moved, 1
    )
    d_load = _contract(steps.s, d_wrench)
    # d S_s / dq contracted with W_s: through T(Omega) and through dOmega/dq.
    grad = steps.tangent.gradient(wrench, steps.d_omega)
    d_load += _contract(grad, steps.d_omega)
    # T(Omega)^T W contracted with d2Omega/dq2 = c (ad_{Phi1_a} Phi2_b + ad_{Phi1_b} Phi2_a).
    z = steps.tangent.transpose_apply(wrench)
    cross = _contract(
        tree.commutator[:, None, None] * (ad_transpose_wrench(z) @ tree.phi1), tree.phi2
    )
    d_load += cross + cross.T
    return load, d_load


def _contract(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return sum_s a_s^T b_s for stacks (S, 6, n) and (S, 6, m)."""
    return a.reshape(-1, a.shape[2]).T @ b.reshape(-1, b.shape[2])
