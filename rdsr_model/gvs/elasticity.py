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

"""Screw stiffness of the soft body with embedded rods, eqs. (11), (13), (18)."""

from __future__ import annotations

import numpy as np

from .description import Body, RodSet


def body_stiffness(body: Body) -> np.ndarray:
    """Sigma^1 = diag(G Jx, E Jy, E Jz, E A, G A, G A) of the annular body."""
    ro, ri = body.outer_radius, body.inner_radius
    area = np.pi * (ro**2 - ri**2)
    inertia = np.pi * (ro**4 - ri**4) / 4.0
    shear = body.youngs_modulus / (2.0 * (1.0 + body.poisson_ratio))
    e = body.youngs_modulus
    return np.diag(
        [shear * 2.0 * inertia, e * inertia, e * inertia, e * area, shear * area, shear * area]
    )


def rod_bending_stiffness(body: Body, rods: RodSet) -> np.ndarray:
    """
    Sigma^3 - Sigma^2 of one rod about its own axis (eq. 18).

    g^k is a pure translation by the rod offset, and Sigma^2, Sigma^3 have no
    linear block, so Ad*_{g^k} (Sigma^3 - Sigma^2) Ad_{g^k}^{-1} keeps only the
    angular block: the force-generating (parallel-axis) terms stay in the
    actuation load (10).
    """
    inertia = np.pi * rods.radius**4 / 4.0
    g_rod = rods.youngs_modulus / (2.0 * (1.0 + rods.poisson_ratio))
    g_body = body.youngs_modulus / (2.0 * (1.0 + body.poisson_ratio))
    torsion = (g_rod - g_body) * 2.0 * inertia
    bending = (rods.youngs_modulus - body.youngs_modulus) * inertia
    return np.diag([torsion, bending, bending, 0.0, 0.0, 0.0])


def generalized_stiffness(phi: np.ndarray, weights: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """K = integral of Phi^T Sigma Phi dX (eq. 13) by quadrature over one link."""
    return np.einsum('p,pia,ij,pjb->ab', weights, phi, sigma, phi)
