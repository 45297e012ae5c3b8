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

"""Quadrature: Gauss-Legendre rules, and the collocation points of a Zanna step."""

from __future__ import annotations

import numpy as np

# The two Gauss points on [0, 1], where the 4th-order Zanna step samples the strain.
GAUSS_2_POINTS = (0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0)


def gauss_legendre(start: float, end: float, points: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the Gauss-Legendre points and weights of ``points`` nodes on [start, end]."""
    x, w = np.polynomial.legendre.leggauss(points)
    half = 0.5 * (end - start)
    return start + half * (x + 1.0), half * w


def collocation_points(start: float, length: float, fourth_order: bool) -> tuple[float, float]:
    """Local abscissae of the step's collocation points."""
    if fourth_order:
        return start + GAUSS_2_POINTS[0] * length, start + GAUSS_2_POINTS[1] * length
    return start + 0.5 * length, start + 0.5 * length
