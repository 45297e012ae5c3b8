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

"""3-D drawing of the backbone with the sensor spans marked (matplotlib, Agg)."""

from __future__ import annotations

import numpy as np

from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler, sensor_strains


def plot_backbone(model: RobotModel, q: np.ndarray, path: str, samples: int = 80) -> None:
    """Draw the backbone in 3-D with the sensor spans marked, as a PNG."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    poses, _, spans = ShapeSampler(model, samples, span_points=8).shape(q)
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection='3d')
    ax.plot(*poses[:, :3, 3].T, color='0.2', lw=2, label='backbone')
    strains = sensor_strains(model, q)
    limit = max(float(np.max(np.abs(strains))) if strains.size else 0.0, 1e-6)
    cmap = plt.get_cmap('coolwarm')
    for sensor, strain, points in zip(model.sensors, strains, spans):
        ax.plot(*points.T, color=cmap(0.5 + 0.5 * strain / limit), lw=3)
        ax.text(*points[-1], sensor.name, fontsize=6)
    tip = poses[-1, :3, 3]
    ax.scatter(*tip, color='k', s=12)
    all_points = poses[:, :3, 3]
    centre = 0.5 * (all_points.max(0) + all_points.min(0))
    half = 0.5 * max(float(np.ptp(all_points, axis=0).max()), 0.05) + 0.03
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_title(f'{model.description.name}: sensors coloured by strain (±{limit:.3f})')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
