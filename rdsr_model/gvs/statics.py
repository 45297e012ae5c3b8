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
Static equilibrium (12) with the rod-length constraints (16)-(17).

Unknowns x = (q, u), u the forces of the length-controlled rods (u > 0 pulls).
A rod pulled with force u does work -u dl on the body, so with B = dl/dq
(eq. 14, read as B = integral Phi_xi^T Phi_a dX) the equilibrium reads

    r_q = K q + B(q) u - Q_e(q) = 0,     r_l = l(q) - l_cmd (1 + c u) = 0,

which is the paper's (12) with its actuation sign folded into u; c = 1 / EA where the rods
are axial springs (``Scene.rod_compliance``), else 0. The Jacobian is analytic:
[[K + d(B u)/dq - dQ_e/dq, B], [B^T, -diag(l_cmd c)]]. Only the effects the
scene calls for are assembled: without loads there is no kinematic recursion.
With numba the residual and the Jacobian are one compiled call each (statics_numba),
as is a warm solve from a factorisation (``warm_solve``); ``assemble`` is the numpy
reference.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..maths.quadrature import GAUSS_2_POINTS
from . import kinematics
from .description import RigidLink
from .kinematics import generalized_load, generalized_loads, TreeBuilder
from .model import RobotModel
from .scene import Scene

FORCE_COLUMNS = (0, 1, 2)       # of a wrench (fx, fy, fz, mx, my, mz): its force


class WarmRun(NamedTuple):
    """
    The outcome of a compiled warm solve (``StaticsProblem.warm_solve``).

    ``outcome``: 'converged', 'gave up' or 'not finite'; ``evaluations``: residuals taken;
    ``norm``: |R r|_inf at the last iterate x, r its residual; ``predicted``: the predictor.
    """

    outcome: str
    evaluations: int
    norm: float
    x: np.ndarray
    r: np.ndarray
    predicted: np.ndarray


class StaticsProblem:
    """
    Residual and Jacobian of one robot in one scene.

    ``tip_load``: keep a tip load even while the scene's is zero (or absent), so that
    ``set_tip_wrench`` and ``tip_wrench_rate`` work from zero, as a tip-load estimate needs.
    ``contact``: (link name, local abscissa in m) of a point force along the body, zero until
    ``set_contact_force`` (a dead load, base axes), its rate ``contact_force_rate``: a contact
    estimate's. The compiled kernels work in arrays made once per problem: one thread at a time.
    """

    def __init__(self, model: RobotModel, scene: Scene, tip_load: bool = False,
                 contact: tuple[str, float] | None = None):
        self.model = model
        self.scene = scene
        self.active = np.array(
            [rod.actuated and scene.rod_actuation for rod in model.rods], dtype=bool
        )
        self.active_index = np.flatnonzero(self.active)
        self.rod_names = [rod.name for rod, on in zip(model.rods, self.active) if on]
        self.dof = model.dof
        self.size = model.dof + self.active_index.size
        self.stiffness = model.body_stiffness + (
            model.rod_stiffness if scene.rod_stiffness else 0.0
        )
        self.modulus_links = list(model.bases)    # soft links, each with its body modulus
        self.modulus_scale = np.ones(len(self.modulus_links))
        self._modulus_parts = None      # dK/ds per soft link (``set_modulus_scale``), when used
        self._unit_cases: dict = {}     # the unit loads of ``_unit_rates``, per point and columns
        self.rest_lengths = model.rod_paths.rest[self.active]
        self.rod_compliance = (self.active_index.size > 0 and (
            scene.rod_compliance if scene.rod_compliance is not None
            else rods_dependent(model, self.active_index)))
        # 1 / EA of each actuated rod where the rods are axial springs, else 0 (inextensible)
        self.compliance = (1.0 / model.rod_axial_stiffness[self.active] if self.rod_compliance
                           else np.zeros(self.active_index.size))
        first = model.links[0].body
        self.force_scale = (
            first.youngs_modulus * np.pi * (first.outer_radius**2 - first.inner_radius**2)
        )
        self.row_scale = np.concatenate([np.abs(np.diag(self.stiffness)), self.rest_lengths])
        self.col_scale = np.concatenate(
            [np.ones(self.dof), np.full(self.active_index.size, self.force_scale)]
        )
        self.jacobian_scale = self.col_scale[None, :] / self.row_scale[:, None]
        self.tree = None
        self.load_version = 0
        self._tip = None  # (index of the tip load among the point loads, 0 dead / 1 follower)
        self._tip_load = tip_load
        self._contact_at = contact
        self._contact = None        # (index of the contact among the point loads, 0: dead)
        if scene.has_loads or tip_load or contact is not None:
            self._build_loads()
        arguments = _compiled_arguments(self) if _COMPILED is not None else None
        self._compiled_args, self._jacobian_args = arguments or (None, None)

    def _build_loads(self) -> None:
        model, scene = self.model, self.scene
        points: list[tuple[int, float]] = []
        dead: list[np.ndarray] = []
        follower: list[np.ndarray] = []

        def add(link: int, x: float, wrench: np.ndarray, is_dead: bool) -> None:
            points.append((link, x))
            dead.append(wrench if is_dead else np.zeros(6))
            follower.append(np.zeros(6) if is_dead else wrench)

        if scene.has_gravity:
            for i, link in enumerate(model.links):
                if isinstance(link, RigidLink):
                    if link.mass > 0.0:
                        add(
                            i,
                            0.5 * link.length,
                            np.concatenate([np.zeros(3), link.mass * scene.gravity]),
                            True,
                        )
                    continue
                h = link.length / link.intervals
                weight = 0.5 * h * model.line_density(i)
                for a in np.arange(link.intervals) * h:
                    for c in GAUSS_2_POINTS:
                        add(
                            i,
                            a + c * h,
                            np.concatenate([np.zeros(3), weight * scene.gravity]),
                            True,
                        )
        if scene.has_tip_wrench or self._tip_load:
            last = len(model.links) - 1
            tip_point = len(points)
            wrench = scene.tip_wrench if scene.tip_wrench is not None else np.zeros(6)
            add(last, model.links[last].length, _moment_first(wrench), scene.tip_frame == 'base')
        names = [link.name for link in model.links]

        def located(field: str, link: str, position: float) -> int:
            if link not in names:
                raise ValueError(
                    f'{field}.link: {link!r} is not a link; accepted: {", ".join(names)}'
                )
            i = names.index(link)
            if not 0.0 <= position <= model.links[i].length:
                raise ValueError(
                    f'{field}.position: {position} outside [0, {model.links[i].length}] m'
                )
            return i

        for pw in scene.point_wrenches:
            add(located('point_wrench', pw.link, pw.position), pw.position,
                _moment_first(pw.wrench), pw.frame == 'base')
        if self._contact_at is not None:
            link, position = self._contact_at
            self._contact = (len(points), 0)
            add(located('contact', link, position), position, np.zeros(6), True)
        tree, stations, _ = model.build_tree(points)
        self.tree = tree
        self._stations = stations
        self._distinct = len(set(stations)) == len(stations)
        self._point_loads = (np.array(dead), np.array(follower))
        if scene.has_tip_wrench or self._tip_load:
            self._tip = (tip_point, 0 if scene.tip_frame == 'base' else 1)
        self._assemble_loads()

    def _assemble_loads(self, kinds=(0, 1)) -> None:
        """Sum the point loads into the dead (kind 0) and follower (1) rows, from scratch."""
        rows = [self.dead, self.follower] if kinds != (0, 1) else [None, None]
        for kind in kinds:
            rows[kind] = np.zeros((self.tree.size, 6))
            if self._distinct:      # one load a station: add.at's sums, without its cost
                rows[kind][self._stations] += self._point_loads[kind]
            else:
                np.add.at(rows[kind], self._stations, self._point_loads[kind])
        self.dead, self.follower = rows
        if getattr(self, '_compiled_args', None) is not None:      # the new loads in place
            args = self._compiled_args
            self._compiled_args = args[:9] + (self.dead, self.follower) + args[11:]

    def set_tip_wrench(self, wrench) -> None:
        """
        Set the tip wrench (fx, fy, fz, mx, my, mz), in the same frame.

        Only for a problem built with a tip load; cheaper than a new problem, and the
        rows come out exactly as a new problem's would.
        """
        if self._tip is None:
            raise ValueError('tip_wrench: this problem was built without a tip load')
        scene = self.scene.with_tip_wrench(wrench)  # checks the wrench
        point, kind = self._tip
        self._point_loads[kind][point] = _moment_first(scene.tip_wrench)
        self._assemble_loads((kind,))
        self.scene = scene
        self.load_version += 1

    def set_modulus_scale(self, scale) -> None:
        """
        Scale each soft link's body modulus: ``scale`` s_j, one per ``modulus_links``.

        K = K(1) + sum_j (s_j - 1) K_j, K_j = ``RobotModel.modulus_stiffness`` of link j (K is
        linear in E), set in place, so the compiled kernels see it; the rows keep their
        nominal scaling. The answers are those of a model built with the scaled moduli.
        """
        scale = np.asarray(scale, dtype=float).reshape(-1)
        if scale.shape != self.modulus_scale.shape or not (
                (scale > 0.0) & (scale < np.inf)).all():
            raise ValueError(f'modulus_scale: expected {self.modulus_scale.size} values in '
                             f'(0, inf), one per soft link, got {scale.tolist()}')
        parts = self._modulus_stiffness()
        np.add(self._nominal_stiffness, ((scale - 1.0) @ parts.reshape(scale.size, -1)
                                         ).reshape(self.stiffness.shape), out=self.stiffness)
        self.modulus_scale = scale
        self.load_version += 1

    def stiffness_change(self, scale) -> np.ndarray:
        """Return K - K(scale) (dof, dof): K's change since the modulus scales were ``scale``."""
        change = self.modulus_scale - np.asarray(scale, dtype=float)
        return np.tensordot(change, self._modulus_stiffness(), 1)

    def modulus_rate(self, x: np.ndarray) -> np.ndarray:
        """Return dr/ds (size, soft links) for the modulus scales s: (K_j q, 0) (eq. 12)."""
        rate = np.zeros((self.size, self.modulus_scale.size))
        rate[:self.dof] = np.tensordot(self._modulus_stiffness(), x[:self.dof], (2, 0)).T
        return rate

    def _modulus_stiffness(self) -> np.ndarray:
        """Return the K_j of ``set_modulus_scale``, made on first use, and keep K(1)."""
        if self._modulus_parts is None:
            rods = self.scene.rod_stiffness
            self._modulus_parts = np.array([self.model.modulus_stiffness(i, with_rods=rods)
                                            for i in self.modulus_links])
            self._nominal_stiffness = self.stiffness.copy()
        return self._modulus_parts

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return q and the force of every rod (zero for free rods)."""
        forces = np.zeros(len(self.model.rods))
        forces[self.active_index] = x[self.dof:]
        return x[: self.dof], forces

    def compiled(self) -> bool:
        """Tell whether the residual, its Jacobian and warm solves run on the compiled kernels."""
        return self._compiled_args is not None and kinematics.using_compiled()

    def residual(self, x: np.ndarray, lengths: np.ndarray, load_scale: float = 1.0) -> np.ndarray:
        """
        Return the residual r(x) of eq. (12) alone (loads scaled by ``load_scale``).

        In one compiled call when the compiled kernels are in use (statics_numba), else
        ``assemble``'s.
        """
        if not self.compiled():
            return self.assemble(x, lengths, load_scale, jacobian=False)[0]
        r = np.empty(self.size)
        _COMPILED.residual_kernel(*self._compiled_args, np.ascontiguousarray(x, dtype=float),
                                  np.ascontiguousarray(lengths, dtype=float), float(load_scale),
                                  self.tree is not None, r)
        return r

    def warm_solve(self, x0: np.ndarray, r0: np.ndarray, lengths0: np.ndarray,
                   lengths: np.ndarray, lu: np.ndarray, piv: np.ndarray, tolerance: float,
                   max_step: float, max_iterations: int, refresh_ratio: float, guard: float,
                   load_scale: float = 1.0, predictor_cap: float = np.inf) -> WarmRun | None:
        """
        Run ``statics_numba.warm_solve_kernel`` from the solution x0 at ``lengths0``.

        r0 = r(x0) at ``lengths0`` and ``load_scale``, (lu, piv) the factors of R J C near x0;
        ``predictor_cap``: the largest change of a coordinate of q the predictor may make.
        None unless the compiled kernels are in use.
        """
        if not self.compiled():
            return None
        x, r, predicted = np.empty(self.size), np.empty(self.size), np.empty(self.size)
        outcome, evaluations, norm = _COMPILED.warm_solve_kernel(
            *self._compiled_args, self.tree is not None, float(load_scale), x0, r0, lengths0,
            lengths, lu, piv, self.row_scale, self.col_scale, tolerance, max_step,
            float(predictor_cap), max_iterations, refresh_ratio, guard, x, r, predicted)
        return WarmRun(_OUTCOMES[outcome], evaluations, norm, x, r, predicted)

    def evaluate(
        self, x: np.ndarray, lengths: np.ndarray, load_scale: float = 1.0, jacobian: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """
        Residual and (optionally) its analytic Jacobian at x.

        Each in one compiled call when the compiled kernels are in use (statics_numba), else
        ``assemble``'s.
        """
        if not jacobian:
            return self.residual(x, lengths, load_scale), None
        if not self.compiled():
            return self.assemble(x, lengths, load_scale, jacobian)
        r, jac = np.empty(self.size), np.empty((self.size, self.size))
        _COMPILED.jacobian_kernel(*self._compiled_args, *self._jacobian_args,
                                  np.ascontiguousarray(x, dtype=float),
                                  np.ascontiguousarray(lengths, dtype=float), float(load_scale),
                                  self.tree is not None, r, jac)
        return r, jac

    def assemble(
        self, x: np.ndarray, lengths: np.ndarray, load_scale: float = 1.0, jacobian: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Residual and (optionally) its analytic Jacobian at x, assembled in numpy."""
        q, forces = self.split(x)
        n = self.dof
        r = np.empty(self.size)
        jac = np.zeros((self.size, self.size)) if jacobian else None
        r[:n] = self.stiffness @ q
        if jacobian:
            jac[:n, :n] = self.stiffness
        if self.active_index.size:
            paths = self.model.rod_paths
            l_all, dl, cache = paths.lengths_and_jacobian(q)
            b_t = dl[self.active_index]
            r[:n] += b_t.T @ x[n:]
            r[n:] = l_all[self.active_index] - lengths * (1.0 + self.compliance * x[n:])
            if jacobian:
                jac[:n, :n] += paths.force_hessian(forces, cache)
                jac[:n, n:] = b_t.T
                jac[n:, :n] = b_t
                jac[n:, n:] = np.diag(-lengths * self.compliance)
        if self.tree is not None and load_scale != 0.0:
            load, d_load = generalized_load(
                self.tree,
                q,
                self.model.base,
                load_scale * self.dead,
                load_scale * self.follower,
                jacobian,
            )
            r[:n] -= load
            if jacobian:
                jac[:n, :n] -= d_load
        return r, jac

    def command_stretch(self, x: np.ndarray) -> np.ndarray:
        """
        Return 1 + u / EA per actuated rod: -dr/dl_cmd on its length row (eq. 16-17).

        The length rows are l(q) - l_cmd (1 + u / EA), so a command change dl moves them by
        -dl (1 + u / EA) at fixed x; 1 for inextensible rods.
        """
        return 1.0 + self.compliance * x[self.dof:]

    def load_rate(self, x: np.ndarray) -> np.ndarray:
        """
        Return dr/ds, the residual's rate of change with the load scale: (-Q_e(q), 0).

        The loads enter r linearly in s (eq. 12), so this does not depend on s.
        """
        rate = np.zeros(self.size)
        if self.tree is not None:
            rate[:self.dof] = -generalized_load(self.tree, x[:self.dof], self.model.base,
                                                self.dead, self.follower, False)[0]
        return rate

    def tip_wrench_rate(self, x: np.ndarray, columns=None) -> np.ndarray:
        """
        Return dr/dw (size, 6: or one per ``columns``) for the tip wrench w, in its frame.

        Q_e is linear in the loads (eq. 15), so column i is -Q_e(q) of the unit wrench e_i at
        the tip alone; it does not depend on w. They come from one call (``generalized_loads``:
        the poses once, a backward pass each). w = (fx, fy, fz, mx, my, mz); ``columns``:
        those of w wanted (default all), in that order.
        """
        if self._tip is None:
            raise ValueError('tip_wrench: this problem was built without a tip load')
        return self._unit_rates(*self._tip, x, columns)

    def set_contact_force(self, force) -> None:
        """Set the contact's force (fx, fy, fz; base axes), as ``set_tip_wrench`` the tip's."""
        if self._contact is None:
            raise ValueError('contact: this problem was built without a contact')
        force = np.asarray(force, dtype=float).reshape(-1)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise ValueError(f'contact force: expected 3 finite values in N, got {force}')
        self._point_loads[0][self._contact[0]] = np.r_[np.zeros(3), force]
        self._assemble_loads((0,))
        self.load_version += 1

    def contact_force_rate(self, x: np.ndarray) -> np.ndarray:
        """Return dr/df (size, 3) for the contact force f (base axes), as ``tip_wrench_rate``."""
        if self._contact is None:
            raise ValueError('contact: this problem was built without a contact')
        return self._unit_rates(*self._contact, x, FORCE_COLUMNS)

    @property
    def contact_force(self) -> np.ndarray:
        """Return the contact's force (fx, fy, fz; base axes), as last set."""
        if self._contact is None:
            raise ValueError('contact: this problem was built without a contact')
        return self._point_loads[0][self._contact[0]][3:].copy()

    def _unit_rates(self, point: int, kind: int, x: np.ndarray, columns=None) -> np.ndarray:
        """Return dr/dw (size, k) of a wrench at one point load, k of its unit wrenches at once."""
        key = (point, kind, None if columns is None else tuple(np.asarray(columns).tolist()))
        if key not in self._unit_cases:
            units = np.eye(6) if columns is None else np.eye(6)[list(key[2])]
            # The unit wrenches at the station, moment first, as load cases of one call.
            cases = np.zeros((2, len(units), self.tree.size, 6))
            cases[kind, :, self._stations[point]] = [_moment_first(unit) for unit in units]
            self._unit_cases[key] = cases
        cases = self._unit_cases[key]
        rate = np.zeros((self.size, cases.shape[1]))
        rate[:self.dof] = -generalized_loads(self.tree, x[:self.dof], self.model.base,
                                             cases[0], cases[1]).T
        return rate

    def merit(self, r: np.ndarray) -> float:
        """Squared 2-norm of the scaled residual, for the line search."""
        scaled = r / self.row_scale
        return float(scaled @ scaled)

    def scaled_norm(self, r: np.ndarray) -> float:
        """
        Return the max of residual / row scale.

        That is a coordinate error (rad, strain) or a length error over the rest length.
        """
        return float(np.max(np.abs(r) / self.row_scale)) if r.size else 0.0


def rods_dependent(model: RobotModel, active: np.ndarray) -> bool:
    """
    Tell whether the actuated rods' lengths are linearly dependent in q (rank of dl/dq).

    Tested at rest; four rods at 90 degrees have l1 + l3 = l2 + l4 for every q, so
    inextensible rods there leave a combination of their forces undetermined.
    """
    jacobian = model.rod_paths.lengths_and_jacobian(np.zeros(model.dof))[1][active]
    values = np.linalg.svd(jacobian, compute_uv=False)
    return bool(values.size < active.size
                or values[-1] <= 1e-9 * max(values[0], np.finfo(float).tiny))


def _compiled_module():
    """Return the compiled residual's module, or None without numba."""
    try:
        from . import statics_numba
    except ImportError:
        return None
    return statics_numba


_COMPILED = _compiled_module()
_OUTCOMES = ('converged', 'gave up', 'not finite')     # statics_numba's outcome codes


def _compiled_arguments(problem: StaticsProblem) -> tuple[tuple, tuple] | None:
    """
    Return the arrays the compiled residual takes, and those the Jacobian takes after them.

    Made once per problem, each tuple in its kernel's order. The tree and its work arrays (a
    one-station stand-in without loads), the loads, K, the rod paths' compiled layout (with a
    buffer of the problem's own), and the solver's work arrays; then the load Jacobian's work
    arrays, the rod paths' ``strain_of`` and three buffers (``statics_numba.jacobian_kernel``).
    None where the rod paths have no compiled layout (``PathSet.compiled_layout``).
    """
    n = problem.dof
    layout = problem.model.rod_paths.compiled_layout()
    if layout is None:
        return None
    if problem.tree is not None:
        tree, loads = problem.tree, (problem.dead, problem.follower)
    else:       # the base alone: never run (no loads), but the arguments keep their types
        tree, loads = TreeBuilder(n).build(), (np.zeros((1, 6)), np.zeros((1, 6)))
    stiffness_and_rods = (np.ascontiguousarray(problem.stiffness), *layout[:6],
                          problem.active_index.astype(np.int64), problem.compliance)
    rods = len(problem.model.rods)
    residual = (tree.arrays + (problem.model.base, *loads) + tuple(tree.workspace[:8])
                + stiffness_and_rods + _COMPILED.solver_workspace(rods, n, problem.size))
    jacobian = tuple(tree.workspace[8:]) + (layout[6], np.zeros(rods), np.zeros((n, n)),
                                            np.zeros((n, n)))
    return residual, jacobian


def _moment_first(wrench: np.ndarray) -> np.ndarray:
    """(fx, fy, fz, mx, my, mz) -> (mx, my, mz, fx, fy, fz)."""
    return np.concatenate([wrench[3:], wrench[:3]])
