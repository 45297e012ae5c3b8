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
Is a converged equilibrium a physical one? Its stability, and the limits of the model.

**Stability.** The rods are length-controlled, so their forces u are the Lagrange multipliers
of l(q) = l_cmd in eq. (12). An equilibrium is stable when the tangent stiffness
H = dr_q/dq = K + d(Bu)/dq - dQ_e/dq is positive definite on the directions the rods allow,
Z = null(dl/dq). With D = diag(K), the test is on M = Z^T D^-1/2 H D^-1/2 Z (Z orthonormal in
the scaled coordinates), so the smallest eigenvalue reads as a fraction of the elastic
stiffness: 1 for a coordinate as stiff as at rest, 0 at a bifurcation or limit point, negative
when the equilibrium is unstable. A dead tip moment makes H unsymmetric (the load is not
conservative); then the eigenvalue with the smallest real part decides (divergence).
Rods solved as axial springs (``rod_compliance``) are not constraints but stiffness: the
test is then on D^-1/2 (H + B^T C^-1 B) D^-1/2, B = dl/dq and C = diag(l_cmd / EA), the
Schur complement of the Jacobian, the tangent of the energy in q alone.
A Jacobian passed in (a solver's last, perhaps from a chord step a few mm of rod travel back)
decides only a clear verdict: below a ``margin`` the check is repeated on the exact one.
For a symmetric M no eigenvalue is needed for the verdict: lambda_min(M) > t iff M - t I is
positive definite iff its Cholesky factorisation exists (Golub & Van Loan, Matrix
Computations, 4th ed., sec. 4.2): k^3 / 3 flops for a k x k M, a quarter of the 4 k^3 / 3 of
the tridiagonalisation that computing its eigenvalues starts with (sec. 8.3.1), and no
iterations. The eigenvalue itself, for diagnostics and messages, is computed when first read.

**Validity.** Warnings, not errors: the answer is still the model's, but the model is past
what it can be trusted for.
- The section inverts: a fibre on the body's outer surface has (nu + omega x d) . e1 <= 0, its
  tangent turned past the section's plane (a radius of curvature below the outer radius).
- The material law is linear: an outer-surface fibre strained beyond ``max_material_strain``.
- A pushed rod beyond its buckling load. The rod is held laterally by the silicone around its
  channel, a beam on an elastic (Winkler) foundation: P_cr = 2 sqrt(k E_r I_r), with the
  foundation modulus k taken as the body's Young's modulus (the usual estimate for a fibre in a
  soft matrix, good to a factor of about 2); never below the rod's own Euler load, pinned at
  both ends over its length.
- A rod force beyond ``max_rod_force``.
- A Jacobian whose condition number passes ``DETERMINED_CONDITION``: the command leaves a
  direction of the answer free (four inextensible rods at 90 degrees share a force freely).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import kinematics
from .description import SoftLink
from .kinematics import REST_STRAIN
from .model import RobotModel
from .sampling import TipKinematics
from .statics import StaticsProblem

SURFACE_ANGLES = 16        # fibres sampled around the outer surface
POINTS_PER_INTERVAL = 4    # abscissae sampled along each integration interval
STABLE_EIGENVALUE = 1e-9   # the smallest scaled eigenvalue above which an equilibrium is stable
PUSH_LIMIT = "a push at most the rod's buckling load in its channel"   # force limits' rule
DETERMINED_CONDITION = 1e12     # condition of R J C beyond which the answer is not determined
EPS = np.finfo(np.float64).eps


def _load_kernels():
    """Return the compiled (stability, surface) kernels, or None without numba."""
    try:
        from .checks_numba import reduced_tangent_kernel, surface_extremes_kernel
    except ImportError:
        return None
    return reduced_tangent_kernel, surface_extremes_kernel


_KERNELS = _load_kernels()


def compiled_checks() -> bool:
    """Return whether the checks run compiled (numba present, ``kinematics.use_compiled``)."""
    return _KERNELS is not None and kinematics.using_compiled()


@dataclass(frozen=True, init=False, eq=False, repr=False)
class Stability:
    """
    Whether an equilibrium is stable, and its smallest scaled stiffness eigenvalue.

    ``Stability(stable, min_eigenvalue)``; a check of a symmetric M gives ``Stability(stable,
    reduced=M)`` instead: its verdict came from a Cholesky factorisation, and the eigenvalue
    is computed from M when first read. The eigenvalue is infinite when the rods leave no
    direction free (as many rods as DOF). Two are equal when their verdicts and eigenvalues
    are.
    """

    stable: bool
    reduced: np.ndarray | None      # M (symmetric) to compute the eigenvalue from, or None

    def __init__(self, stable: bool, min_eigenvalue: float | None = None, *,
                 reduced: np.ndarray | None = None):
        """Hold ``stable`` and ``min_eigenvalue``, or the ``reduced`` M it is computed from."""
        if (min_eigenvalue is None) == (reduced is None):
            raise TypeError('Stability takes min_eigenvalue or reduced, one of the two')
        object.__setattr__(self, 'stable', bool(stable))
        object.__setattr__(self, 'reduced', reduced)
        if min_eigenvalue is not None:      # where cached_property keeps its value
            self.__dict__['min_eigenvalue'] = float(min_eigenvalue)

    @cached_property
    def min_eigenvalue(self) -> float:
        """Return the smallest eigenvalue of M (see ``smallest_eigenvalue``)."""
        return smallest_eigenvalue(self.reduced, True)

    def __eq__(self, other: object) -> bool:
        """Return whether the verdicts and the eigenvalues are equal."""
        if not isinstance(other, Stability):
            return NotImplemented
        return self.stable == other.stable and self.min_eigenvalue == other.min_eigenvalue

    def __repr__(self) -> str:
        """Return ``Stability(stable=..., min_eigenvalue=...)``."""
        return f'Stability(stable={self.stable}, min_eigenvalue={self.min_eigenvalue!r})'


@dataclass(frozen=True)
class ValidityLimits:
    """Where the model stops being credible (SI units)."""

    max_material_strain: float = 0.5    # silicone: a linear law is credible to about 50 %
    max_rod_force: float = 30.0         # N, pulling or pushing


def stability(problem: StaticsProblem, x: np.ndarray, lengths: np.ndarray,
              jacobian: np.ndarray | None = None, margin: float = 0.0) -> Stability:
    """
    Return the stability of the equilibrium x = (q, u) of ``problem`` at the rod ``lengths``.

    ``jacobian``: the residual's Jacobian if known (a solver's last, which may have been
    evaluated a step or a chord step away from x), which saves its evaluation. Its verdict
    stands only if stable with the smallest eigenvalue above ``margin``; else the Jacobian
    is evaluated at x and the check repeated on it. Without ``jacobian`` it is evaluated.
    """
    check = None if jacobian is None else stable_on(problem, jacobian, margin)
    if check is not None:
        return check
    return _stability_of(problem, problem.evaluate(x, lengths)[1], STABLE_EIGENVALUE)


def stable_on(problem: StaticsProblem, jacobian: np.ndarray, margin: float) -> Stability | None:
    """
    Return the verdict of a given Jacobian if stable with the smallest eigenvalue above margin.

    None otherwise: then only the Jacobian at the equilibrium decides (``stability``).
    """
    check = _stability_of(problem, jacobian, max(margin, STABLE_EIGENVALUE))
    return check if check.stable else None


class KeptStability:
    """
    ``stability`` along a solver's answers, with a verdict per kept Jacobian.

    Warm solves reuse one factorisation, and its J, over many answers. A verdict that J gives
    above ``margin`` (``stable_on``) depends on that J alone, so it is made once and stands
    for every answer on it; otherwise J is evaluated at each answer.
    """

    def __init__(self, margin: float):
        self.margin = margin
        self._kept: tuple[np.ndarray, Stability] | None = None   # a Jacobian and its verdict

    def __call__(self, problem: StaticsProblem, x: np.ndarray, lengths: np.ndarray,
                 jacobian: np.ndarray | None) -> Stability:
        """Return ``stability(problem, x, lengths, jacobian, margin)``."""
        if jacobian is not None and self._kept is not None and self._kept[0] is jacobian:
            return self._kept[1]
        check = None if jacobian is None else stable_on(problem, jacobian, self.margin)
        self._kept = None if check is None else (jacobian, check)
        return check if check is not None else stability(problem, x, lengths)


def _stability_of(problem: StaticsProblem, jac: np.ndarray, threshold: float) -> Stability:
    """
    Return whether the smallest eigenvalue of M from ``jac`` exceeds ``threshold``.

    As a Stability: ``stable`` is that verdict (stability itself for ``STABLE_EIGENVALUE``).
    For a symmetric M it is whether M - threshold I is positive definite (a Cholesky
    factorisation, see the module docstring), the eigenvalue computed only when read; else the
    eigenvalue with the smallest real part, computed here, decides.
    """
    if problem.rod_compliance:
        reduced, symmetric = compliant_tangent(jac, problem.stiffness, problem.dof)
        above = symmetric and eigenvalues_exceed(reduced, threshold)
    elif compiled_checks():
        reduced, symmetric, above = _KERNELS[0](jac, problem.stiffness, problem.dof, threshold)
    else:
        reduced, symmetric = reduced_tangent(jac, problem.stiffness, problem.dof)
        above = symmetric and eigenvalues_exceed(reduced, threshold)
    if symmetric:
        return Stability(above, reduced=reduced)
    smallest = smallest_eigenvalue(reduced, symmetric)
    return Stability(smallest > threshold, smallest)


def reduced_tangent(jac: np.ndarray, stiffness: np.ndarray, n: int) -> tuple[np.ndarray, bool]:
    """
    Return M = Z^T D^-1/2 H D^-1/2 Z and whether it is symmetric (see the module docstring).

    ``jac``: the residual's Jacobian (n + m, n + m), H its block jac[:n, :n], dl/dq the rows
    below; D = diag(``stiffness``). Z spans null(dl/dq D^-1/2) as scipy's ``null_space`` does
    (an SVD, rank cutoff eps max(m, n) times the largest singular value). Symmetric as
    ``np.allclose(M, M.T, rtol=1e-9, atol=1e-12 max|M|)``. The numpy reference of the
    compiled ``checks_numba.reduced_tangent_kernel``.
    """
    scale = 1.0 / np.sqrt(np.abs(np.diag(stiffness)))
    tangent = scale[:, None] * jac[:n, :n] * scale[None, :]
    constraints = jac[n:, :n] * scale[None, :]
    if constraints.shape[0]:
        _, s, vh = np.linalg.svd(constraints)
        rank = np.count_nonzero(s > s.max() * (EPS * max(constraints.shape)))
        basis = vh[rank:].T
    else:
        basis = np.eye(n)
    reduced = basis.T @ tangent @ basis
    if not reduced.size:
        return reduced, True
    atol = 1e-12 * np.abs(reduced).max()
    return reduced, bool(np.all(np.abs(reduced - reduced.T) <= atol + 1e-9 * np.abs(reduced.T)))


def compliant_tangent(jac: np.ndarray, stiffness: np.ndarray, n: int
                      ) -> tuple[np.ndarray, bool]:
    """
    Return M = D^-1/2 (H + B^T C^-1 B) D^-1/2 for rods as axial springs, and its symmetry.

    ``jac`` = [[H, B^T], [B, -C]], C = diag(l_cmd / EA) > 0: the rods' springs stiffen every
    direction that stretches them, so the tangent of the energy in q alone is the Schur
    complement, positive definite at a stable equilibrium; D = diag(``stiffness``). Symmetric
    as ``reduced_tangent``'s.
    """
    scale = 1.0 / np.sqrt(np.abs(np.diag(stiffness)))
    constraints = jac[n:, :n]
    tangent = jac[:n, :n] + constraints.T @ (constraints / -np.diag(jac[n:, n:])[:, None])
    reduced = scale[:, None] * tangent * scale[None, :]
    atol = 1e-12 * np.abs(reduced).max()
    return reduced, bool(np.all(np.abs(reduced - reduced.T) <= atol + 1e-9 * np.abs(reduced.T)))


def smallest_eigenvalue(reduced: np.ndarray, symmetric: bool) -> float:
    """
    Return the smallest eigenvalue of M (the smallest real part if not ``symmetric``).

    Infinite for an empty M: the rods fix every coordinate.
    """
    if not reduced.size:
        return math.inf
    if symmetric:
        return float(np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0])
    return float(np.min(np.linalg.eigvals(reduced).real))


def eigenvalues_exceed(reduced: np.ndarray, threshold: float) -> bool:
    """
    Return whether every eigenvalue of (M + M^T) / 2 exceeds ``threshold`` (True for an empty M).

    Whether (M + M^T) / 2 - threshold I has a Cholesky factor, i.e. is positive definite. The
    numpy reference of the test in the compiled ``checks_numba.reduced_tangent_kernel``.
    """
    if not reduced.size:
        return True
    shifted = 0.5 * (reduced + reduced.T) - threshold * np.eye(reduced.shape[0])
    try:
        np.linalg.cholesky(shifted)
    except np.linalg.LinAlgError:
        return False
    return True


def rod_compliance_effect(problem: StaticsProblem, x: np.ndarray, lengths: np.ndarray,
                          jacobian: np.ndarray) -> float:
    """
    Return how far (m) the tip would move were inextensible rods axial springs, to first order.

    At the solution x of ``problem`` (rods inextensible; ``jacobian`` its J there), the springs
    add -l_cmd u / EA to each length row; one Newton step dx = -J^-1 dr (J with the springs'
    diagonal) moves the tip by dp = R J_v dq (``TipKinematics``).
    """
    model, n = problem.model, problem.dof
    compliance = 1.0 / model.rod_axial_stiffness[problem.active]
    change = np.zeros(problem.size)
    change[n:] = -lengths * compliance * x[n:]
    springs = jacobian.copy()
    springs[n:, n:] -= np.diag(lengths * compliance)
    step = np.linalg.solve(springs, -change)
    tip_jacobian = TipKinematics.of(model).pose_and_jacobian(x[:n])[1]
    return float(np.linalg.norm(tip_jacobian[3:] @ step[:n]))


class RodSprings:
    """
    Whether the rods are axial springs: a setting (True, False), or None: decided by their effect.

    ``decide`` estimates, at an answer with inextensible rods, how far their stretch would move
    the tip (``rod_compliance_effect``); under None, beyond ``tolerance`` the rods become springs
    for good (``springs``): springs are never the less accurate model, and cost a diagonal in
    the Jacobian. Every solver of the package that takes the rods' compliance as a setting
    (the strain selector, the estimator and inverse cores) decides with one of these.
    """

    def __init__(self, setting: bool | None, tolerance: float):
        self.setting = setting
        self.tolerance = tolerance
        self.springs = setting is True
        self.effect: float | None = None    # m, at the last decision

    @property
    def scene_setting(self) -> bool | None:
        """Return the ``Scene.rod_compliance`` of the solvers now (None: dependent rods only)."""
        return True if self.springs else self.setting

    def decide(self, problem: StaticsProblem, x: np.ndarray, lengths: np.ndarray,
               jacobian: np.ndarray | None = None) -> bool:
        """Estimate the rods' stretch at an answer; return True if it makes them springs now."""
        if problem.rod_compliance or not problem.active_index.size:
            return False
        if jacobian is None:
            jacobian = problem.evaluate(x, lengths)[1]
        effect = rod_compliance_effect(problem, x, lengths, jacobian)
        self.effect = effect if math.isfinite(effect) else None
        if self.setting is not None or not effect > self.tolerance:
            return False
        self.springs = True
        return True

    def warning(self, problem: StaticsProblem) -> str | None:
        """Return a warning that inextensible rods' stretch would move the tip too far; or None."""
        if problem.rod_compliance or self.effect is None or not self.effect > self.tolerance:
            return None
        return (f'rods: their stretch (EA) would move the tip {1e3 * self.effect:.3g} mm, beyond '
                f'{1e3 * self.tolerance:.3g} mm; solve them as axial springs (rod_compliance on '
                'or auto)')


def rod_buckling_loads(model: RobotModel) -> np.ndarray:
    """Return each rod's buckling load (N) in its channel (see the module docstring)."""
    loads = []
    for rod in model.rods:
        rods = model.links[rod.link].rods
        bending = rods.youngs_modulus * np.pi * rods.radius**4 / 4.0
        crossed = [link for link in model.links[: rod.link + 1] if isinstance(link, SoftLink)]
        foundation = min(link.body.youngs_modulus for link in crossed)
        euler = np.pi**2 * bending / rods.rest_length**2
        loads.append(max(2.0 * np.sqrt(foundation * bending), euler))
    return np.array(loads)


class ValidityCheck:
    """The validity warnings of one model's equilibria (sample points are set up once)."""

    def __init__(self, model: RobotModel, limits: ValidityLimits = ValidityLimits()):
        self.model = model
        self.limits = limits
        angles = np.linspace(0.0, 2 * np.pi, SURFACE_ANGLES, endpoint=False)
        self.cos, self.sin = np.cos(angles), np.sin(angles)
        self.links = []     # (link, its abscissae)
        phis, starts, radius = [], [0], []
        for i in model.bases:
            link = model.links[i]
            x = np.linspace(0.0, link.length, link.intervals * POINTS_PER_INTERVAL + 1)
            phis.append(model.phi(i, x))
            self.links.append((link, x))
            starts.append(starts[-1] + x.size)
            radius.append(link.body.outer_radius)
        # Every link's samples, rows of 6 strains each: one product per check.
        self.phi = np.concatenate(phis).reshape(-1, model.dof)
        self.starts, self.radius = np.array(starts), np.array(radius)
        self.buckling = rod_buckling_loads(model).tolist()

    def warnings(self, q: np.ndarray, rod_forces: np.ndarray,
                 condition: float | None = None) -> list[str]:
        """
        Return one warning per limit the equilibrium (q, rod forces) passes.

        ``condition``: of the solve's Jacobian, if known; beyond ``DETERMINED_CONDITION`` the
        command does not determine the answer.
        """
        out = []
        if condition is not None and not condition <= DETERMINED_CONDITION:
            out.append(f'the answer is not determined by the command: condition {condition:.3g} '
                       f'(beyond {DETERMINED_CONDITION:g}); the rod forces, or a shape, are free '
                       'along a direction the rods do not constrain (dependent rods: solve '
                       'them as axial springs, rod_compliance)')
        xi = (self.phi @ q).reshape(-1, 6) + REST_STRAIN
        surface = _KERNELS[1] if compiled_checks() else surface_extremes
        inverted, where, strains = surface(xi, self.starts, self.radius, self.cos, self.sin)
        most = self.limits.max_material_strain
        for (link, x), folds, at, strain in zip(self.links, inverted.tolist(), where.tolist(),
                                                strains.tolist()):
            if folds:
                out.append(f'{link.name}: the section inverts at {1e3 * x[at]:.1f} mm (an outer '
                           'fibre turns past the section plane)')
            if strain > most:
                out.append(f'{link.name}: surface strain {strain:.2f} beyond the linear material '
                           f'law (max_material_strain {most:g})')
        largest = self.limits.max_rod_force
        for rod, force, critical in zip(self.model.rods, rod_forces.tolist(), self.buckling):
            if -force > critical:
                out.append(f'{rod.name}: pushed with {-force:.2f} N, beyond its buckling load '
                           f'in the channel ({critical:.2f} N)')
            if abs(force) > largest:
                out.append(f'{rod.name}: force {force:.2f} N beyond max_rod_force {largest:g} N')
        return out


def surface_extremes(xi: np.ndarray, starts: np.ndarray, radius: np.ndarray, cos: np.ndarray,
                     sin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return, per link, whether an outer fibre inverts, at which sample first, and the most strain.

    ``xi``: strains (N, 6) at the samples, link l's rows starts[l]:starts[l + 1], its outer
    radius radius[l]. A fibre at d = r (0, cos a, sin a) stretches by nu + omega x d: it
    inverts where (nu + omega x d) . e1 <= 0; ``where`` is the sample (from the link's first)
    of the least of these, the strain the largest ||nu + omega x d| - 1|. The numpy reference
    of the compiled ``checks_numba.surface_extremes_kernel``.
    """
    links = radius.size
    inverted, where, strain = np.zeros(links, bool), np.zeros(links, int), np.empty(links)
    for k in range(links):
        w, v = xi[starts[k]:starts[k + 1], :3], xi[starts[k]:starts[k + 1], 3:]
        # nu + omega x d, written out (d_x = 0).
        dy, dz = radius[k] * cos, radius[k] * sin
        axial = v[:, 0:1] + w[:, 1:2] * dz - w[:, 2:3] * dy
        lateral_y = v[:, 1:2] - w[:, 0:1] * dz
        lateral_z = v[:, 2:3] + w[:, 0:1] * dy
        least = axial.min(axis=1)
        inverted[k], where[k] = np.any(least <= 0.0), np.argmin(least)
        stretch = np.sqrt(axial**2 + lateral_y**2 + lateral_z**2)
        strain[k] = np.abs(stretch - 1.0).max()
    return inverted, where, strain
