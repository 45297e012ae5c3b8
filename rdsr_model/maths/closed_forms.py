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

"""Reference solutions the model is checked against: circular arc and planar elastica."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from .lie import skew


def circular_arc_tip(curvature: float, length: float) -> np.ndarray:
    """Tip of a cantilever along +x bent about +y with constant curvature (toward -z)."""
    k = curvature
    return np.array([np.sin(k * length), 0.0, -(1.0 - np.cos(k * length))]) / k


def elastica_tip(ei: float, gj: float, length: float, force: np.ndarray) -> np.ndarray:
    """
    Tip of an inextensible, unshearable cantilever under a dead tip force, by shooting.

    The rod leaves the origin along +x; Kirchhoff's equations r' = R e1, R' = R omega~,
    m' = -r' x f with omega = C^-1 R^T m are integrated for the unknown base moment until
    the tip moment vanishes.
    """
    force = np.asarray(force, dtype=float)
    stiffness = np.array([gj, ei, ei])

    def rhs(_, y):
        rot = y[3:12].reshape(3, 3)
        omega = rot.T @ y[12:] / stiffness
        dr = rot[:, 0]
        return np.concatenate([dr, (rot @ skew(omega)).reshape(-1), -np.cross(dr, force)])

    def shoot(m0):
        y0 = np.concatenate([np.zeros(3), np.eye(3).reshape(-1), m0])
        return solve_ivp(rhs, (0, length), y0, rtol=1e-12, atol=1e-14).y[:, -1]

    guess = np.cross([length, 0.0, 0.0], force) * 0.5
    m0 = fsolve(lambda m: shoot(m)[12:] * 1e3, guess, xtol=1e-12)
    return shoot(m0)[:3]
