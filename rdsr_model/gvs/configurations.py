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

"""Rod-length commands from arc parameters, as the paper draws its configurations."""

from __future__ import annotations

import numpy as np

from .model import RobotModel


def arc_strain(
    model: RobotModel, link: int, arc_length: float, bending_angle: float, plane_angle: float
) -> np.ndarray:
    """
    Return q that bends one soft link as a constant-curvature arc.

    arc_length (m), bending_angle (rad, total), plane_angle (rad): the direction,
    in the cross-section's y-z plane measured from +y toward +z, toward which the
    link bends. Needs order-0 terms of stretch, bend_y and bend_z.
    """
    basis = model.bases[link]
    names = basis.coordinate_names()
    required = ('stretch_0', 'bend_y_0', 'bend_z_0')
    missing = [n for n in required if n not in names]
    if missing:
        raise ValueError(
            f'{model.links[link].name}.strains: arc configurations need {", ".join(missing)}'
        )
    # Bending toward direction n = (0, cos p, sin p) is a rotation about x^n = (0, -sin p, cos p).
    q = np.zeros(model.dof)
    cols = model.columns[link]
    local = np.zeros(basis.dof)
    local[names.index('stretch_0')] = arc_length / basis.length - 1.0
    local[names.index('bend_y_0')] = -bending_angle * np.sin(plane_angle)
    local[names.index('bend_z_0')] = bending_angle * np.cos(plane_angle)
    q[cols] = local
    return q


def arc_rod_lengths(model: RobotModel, arcs: list[tuple[float, float, float]]) -> np.ndarray:
    """Rod lengths (m) that put each soft link on the given (length, angle, plane) arc."""
    q = sum(arc_strain(model, link, *arc) for link, arc in zip(model.bases, arcs))
    return model.rod_paths.lengths(q)


def random_arcs(
    model: RobotModel,
    rng: np.random.Generator,
    arc_length=(0.155, 0.165),
    bending_angle=(0.0, np.deg2rad(40.0)),
) -> list[tuple[float, float, float]]:
    """Draw (arc length, bending angle, plane angle) per soft link in the paper's ranges."""
    return [
        (rng.uniform(*arc_length), rng.uniform(*bending_angle), rng.uniform(0.0, 2.0 * np.pi))
        for _ in model.bases
    ]
