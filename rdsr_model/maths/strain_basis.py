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

"""Legendre strain bases Phi_xi(X) of eq. (8) on the normalised abscissa X / L."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

# Strain components in twist order (angular first, then linear).
STRAIN_NAMES = ('torsion', 'bend_y', 'bend_z', 'stretch', 'shear_y', 'shear_z')


@dataclass(frozen=True)
class StrainBasis:
    """
    Basis of one soft link: per active strain component, its Legendre order.

    Angular rows carry 1/L so that an order-0 bending coordinate is the total
    bending angle of the link (rad); linear rows are dimensionless strains.
    """

    length: float
    orders: tuple[tuple[int, int], ...]  # (component index, order), in twist order

    @classmethod
    def from_orders(cls, length: float, orders: dict[str, int]) -> 'StrainBasis':
        """Make the basis of a link of ``length`` from strain name -> Legendre order."""
        pairs = tuple(
            (STRAIN_NAMES.index(name), int(orders[name]))
            for name in STRAIN_NAMES
            if name in orders
        )
        return cls(float(length), pairs)

    @property
    def dof(self) -> int:
        """Return the number of coordinates."""
        return sum(order + 1 for _, order in self.orders)

    def coordinate_names(self) -> list[str]:
        """Return the coordinate names, strain then order, e.g. bend_y_0."""
        return [f'{STRAIN_NAMES[c]}_{k}' for c, order in self.orders for k in range(order + 1)]

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """Phi(X) for local abscissae X (m), shape (len(X), 6, dof)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        s = 2.0 * x / self.length - 1.0
        out = np.zeros((x.size, 6, self.dof))
        column = 0
        for component, order in self.orders:
            scale = 1.0 / self.length if component < 3 else 1.0
            for k in range(order + 1):
                out[:, component, column] = scale * legendre.legval(s, np.eye(k + 1)[k])
                column += 1
        return out
