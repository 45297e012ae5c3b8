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
Path lengths of rods and sensors, and their derivatives, eqs. (10), (14), (16)-(17).

A path at offset d from the backbone has length l = integral |nu + omega x d| dX
over its span. With xi = Phi q + xi*, the integrand's argument is affine in q:
v = A q + v*, A = Phi_nu - d~ Phi_omega, v* = (1, 0, 0). So l(q), B = dl/dq and
the Hessian need the strain only, and every quadrature point is independent:
they are evaluated all at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..maths.lie import skew


@dataclass(frozen=True)
class PathPoint:
    """Quadrature points of one path piece on one link."""

    phi: np.ndarray  # (P, 6, n) strain basis at the points
    weights: np.ndarray  # (P,)
    offset: np.ndarray  # (3,) d in the cross-section frame


class PathSet:
    """Lengths of a set of paths (rods or sensors) as functions of q."""

    def __init__(
        self, names: list[str], pieces: list[list[PathPoint]], straight_lengths: np.ndarray
    ):
        self.names = list(names)
        a_rows, weights, index = [], [], []
        for k, path in enumerate(pieces):
            for piece in path:
                a_rows.append(piece.phi[:, 3:, :] - skew(piece.offset) @ piece.phi[:, :3, :])
                weights.append(piece.weights)
                index.append(np.full(piece.weights.size, k))
        self.a = np.concatenate(a_rows)  # (P, 3, n)
        self.weights = np.concatenate(weights)  # (P,)
        self.index = np.concatenate(index)  # (P,)
        self.straight = np.asarray(straight_lengths, float)  # rigid parts, (npaths,)
        self.selector = np.zeros((len(names), self.weights.size))
        self.selector[self.index, np.arange(self.weights.size)] = self.weights
        self.ata = np.einsum('pia,pib->pab', self.a, self.a)
        self.rest = self.lengths(np.zeros(self.a.shape[2]))

    def _tangents(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self.a @ q
        v[:, 0] += 1.0
        norm = np.sqrt(np.einsum('pi,pi->p', v, v))
        return v, norm

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """l(q) (eq. 16-17 in total-length form)."""
        _, norm = self._tangents(q)
        return self.selector @ norm + self.straight

    def lengths_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """l(q) and dl/dq = B(q)^T, with B = integral Phi_xi^T Phi_a dX (eq. 14)."""
        v, norm = self._tangents(q)
        t = v / norm[:, None]
        at_t = (t[:, None, :] @ self.a)[:, 0, :]  # A^T t per point
        cache = {'norm': norm, 'at_t': at_t}
        return self.selector @ norm + self.straight, self.selector @ at_t, cache

    def force_hessian(self, forces: np.ndarray, cache: dict) -> np.ndarray:
        """sum_k u_k d^2 l_k / dq^2 = d(B u)/dq, using dt/dv = (I - t t^T) / |v|."""
        c = forces[self.index] * self.weights / cache['norm']
        at_t = cache['at_t']
        n = at_t.shape[1]
        return (c @ self.ata.reshape(c.size, n * n)).reshape(n, n) - (at_t.T * c) @ at_t
