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
Strain sets: which strains a solve models, at which Legendre orders (eq. 8), on how many intervals.

``PAPER`` is the paper's discretisation (18 DOF on two modules). ``FULL`` has all six strains
(62 DOF): on the study's 56 compared cases its tip is within 0.042 mm of a converged model
(torsion 6, bending 8, stretch 6, shear 6, 16 intervals), where torsion and shear of order 3
were 0.52 mm off. ``LADDER`` orders the sets ``auto`` chooses from by cost; each one's
coordinates are a subset of the next one's, so an answer of one rung is a state of every rung
above it (``embedding``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..maths.strain_basis import STRAIN_NAMES
from .description import RobotDescription, with_discretization
from .model import RobotModel


@dataclass(frozen=True)
class StrainSet:
    """Legendre order per strain (absent: not modelled), intervals and Zanna order per module."""

    name: str
    orders: tuple[tuple[str, int], ...]
    intervals: int
    zanna_order: int = 4

    @classmethod
    def of(cls, name: str, intervals: int, zanna_order: int = 4, **orders: int) -> 'StrainSet':
        """Make a set from strain orders by name; -1 or absent: the strain is not modelled."""
        pairs = tuple((s, int(orders[s])) for s in STRAIN_NAMES if orders.get(s, -1) >= 0)
        return cls(name, pairs, int(intervals), int(zanna_order))

    @property
    def strains(self) -> dict[str, int]:
        """Return the orders as a mapping strain name -> order."""
        return dict(self.orders)

    def label(self) -> str:
        """Return a short label, e.g. ``tw3 b5 e3 sh3 n8`` (absent strains left out)."""
        if not self.orders:
            return 'as described'
        o = self.strains
        parts = [f'{key}{o[name]}' for key, name in (
            ('tw', 'torsion'), ('b', 'bend_y'), ('e', 'stretch'), ('sh', 'shear_y')) if name in o]
        return ' '.join(parts + [f'n{self.intervals}'])

    def apply(self, description: RobotDescription) -> RobotDescription:
        """Return the description with every soft link discretised so; ``DESCRIBED``: as is."""
        if not self.orders:
            return description
        return with_discretization(description, self.strains, self.intervals, self.zanna_order)


PAPER = StrainSet.of('paper', 4, stretch=0, bend_y=3, bend_z=3)
FULL = StrainSet.of('full', 8, torsion=4, bend_y=5, bend_z=5, stretch=3, shear_y=4, shear_z=4)
LADDER = (
    PAPER,
    StrainSet.of('shear', 4, torsion=1, bend_y=3, bend_z=3, stretch=0, shear_y=1, shear_z=1),
    StrainSet.of('medium', 4, torsion=2, bend_y=4, bend_z=4, stretch=2, shear_y=2, shear_z=2),
    FULL,
)
DESCRIBED = StrainSet('custom', (), 0)    # each soft link's strains as its description gives
PRESETS = ('auto', 'paper', 'shear', 'medium', 'full', 'custom')   # every rung is one too


def ladder_of(preset: str, custom: StrainSet = DESCRIBED) -> tuple[StrainSet, ...]:
    """Return the strain sets a preset solves on: ``LADDER`` for auto, else one set."""
    sets = {'auto': LADDER, 'custom': (custom,), **{rung.name: (rung,) for rung in LADDER}}
    if preset not in sets:
        raise ValueError(f'strains: {preset!r}; accepted: {", ".join(PRESETS)}')
    return sets[preset]


def embedding(reduced: RobotModel, enriched: RobotModel) -> np.ndarray:
    """
    Return the columns of ``enriched``'s q that hold ``reduced``'s coordinates, in order.

    The Legendre bases are hierarchical, so a reduced q is the enriched q with these
    entries set and the others zero. ValueError if ``reduced`` is not nested in ``enriched``.
    """
    names = enriched.coordinate_names()
    index = {name: i for i, name in enumerate(names)}
    missing = [name for name in reduced.coordinate_names() if name not in index]
    if missing:
        raise ValueError(f'strains: {missing[0]} is not a coordinate of the richer model')
    return np.array([index[name] for name in reduced.coordinate_names()], dtype=int)
