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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .description import SoftLink
from .kinematics import REST_STRAIN
from .model import RobotModel
from .statics import StaticsProblem

SURFACE_ANGLES = 16        # fibres sampled around the outer surface
POINTS_PER_INTERVAL = 4    # abscissae sampled along each integration interval


@dataclass(frozen=True)
class Stability:
    """
    Whether an equilibrium is stable, and its smallest scaled stiffness eigenvalue.

    The eigenvalue is infinite when the rods leave no direction free (as many rods as DOF).
    """

    stable: bool
    min_eigenvalue: float


@dataclass(frozen=True)
class ValidityLimits:
    """Where the model stops being credible (SI units)."""

    max_material_strain: float = 0.5    # silicone: a linear law is credible to about 50 %
    max_rod_force: float = 30.0         # N, pulling or pushing


def stability(problem: StaticsProblem, x: np.ndarray, lengths: np.ndarray,
              jacobian: np.ndarray | None = None) -> Stability:
    """
    Return the stability of the equilibrium x = (q, u) of ``problem`` at the rod ``lengths``.

    ``jacobian``: the residual's Jacobian there if known (a solver's last one, within a Newton
    step of x, saves its evaluation); else it is evaluated.
    """
    jac = problem.evaluate(x, lengths)[1] if jacobian is None else jacobian
    n = problem.dof
    scale = 1.0 / np.sqrt(np.abs(np.diag(problem.stiffness)))
    tangent = scale[:, None] * jac[:n, :n] * scale[None, :]
    constraints = jac[n:, :n] * scale[None, :]
    basis = null_space(constraints) if constraints.size else np.eye(n)
    if basis.shape[1] == 0:
        return Stability(stable=True, min_eigenvalue=math.inf)   # the rods fix every coordinate
    reduced = basis.T @ tangent @ basis
    if np.allclose(reduced, reduced.T, rtol=1e-9, atol=1e-12 * np.abs(reduced).max()):
        smallest = float(np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0])
    else:
        smallest = float(np.min(np.linalg.eigvals(reduced).real))
    return Stability(stable=smallest > 1e-9, min_eigenvalue=smallest)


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
        self.links = []     # (link, its rows of the samples, abscissae, outer radius)
        phis, start = [], 0
        for i in model.bases:
            link = model.links[i]
            x = np.linspace(0.0, link.length, link.intervals * POINTS_PER_INTERVAL + 1)
            phis.append(model.phi(i, x))
            self.links.append((link, slice(start, start + x.size), x, link.body.outer_radius))
            start += x.size
        self.phi = np.concatenate(phis)     # every link's samples: one product per check
        self.buckling = rod_buckling_loads(model)

    def warnings(self, q: np.ndarray, rod_forces: np.ndarray) -> list[str]:
        """Return one warning per limit the equilibrium (q, rod forces) passes."""
        out = []
        xi = self.phi @ q + REST_STRAIN
        for link, rows, x, radius in self.links:
            # A fibre at d = r (0, cos a, sin a): nu + omega x d, written out (d_x = 0).
            w, v = xi[rows, :3], xi[rows, 3:]
            dy, dz = radius * self.cos, radius * self.sin
            axial = v[:, 0:1] + w[:, 1:2] * dz - w[:, 2:3] * dy
            lateral_y = v[:, 1:2] - w[:, 0:1] * dz
            lateral_z = v[:, 2:3] + w[:, 0:1] * dy
            least = axial.min(axis=1)
            if np.any(least <= 0.0):
                at = x[int(np.argmin(least))]
                out.append(f'{link.name}: the section inverts at {1e3 * at:.1f} mm (an outer '
                           'fibre turns past the section plane)')
            stretch = np.sqrt(axial**2 + lateral_y**2 + lateral_z**2)
            strain = np.abs(stretch - 1.0).max()
            if strain > self.limits.max_material_strain:
                out.append(f'{link.name}: surface strain {strain:.2f} beyond the linear material '
                           f'law (max_material_strain {self.limits.max_material_strain:g})')
        for rod, force, critical in zip(self.model.rods, rod_forces, self.buckling):
            if -force > critical:
                out.append(f'{rod.name}: pushed with {-force:.2f} N, beyond its buckling load '
                           f'in the channel ({critical:.2f} N)')
            if abs(force) > self.limits.max_rod_force:
                out.append(f'{rod.name}: force {force:.2f} N beyond max_rod_force '
                           f'{self.limits.max_rod_force:g} N')
        return out
