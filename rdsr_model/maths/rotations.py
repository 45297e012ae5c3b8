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

"""Rotations as unit quaternions (x, y, z, w, as geometry_msgs/Quaternion) and matrices."""

from __future__ import annotations

import numpy as np


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Return the rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(r: np.ndarray) -> np.ndarray:
    """
    Convert rotation matrices (..., 3, 3) to quaternions (..., 4) x, y, z, w with w >= 0.

    Shepperd's method, vectorised: each matrix uses the largest of the four candidate
    denominators, so the result is accurate for every rotation.
    """
    r = np.asarray(r, dtype=float)
    m = r.reshape(-1, 3, 3)
    d0, d1, d2 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    candidates = np.stack([1 + d0 - d1 - d2, 1 - d0 + d1 - d2, 1 - d0 - d1 + d2, 1 + d0 + d1 + d2])
    k = np.argmax(candidates, axis=0)
    s = 2.0 * np.sqrt(np.maximum(candidates[k, np.arange(m.shape[0])], 1e-300))
    sym = {
        (0, 1): m[:, 0, 1] + m[:, 1, 0], (0, 2): m[:, 0, 2] + m[:, 2, 0],
        (1, 2): m[:, 1, 2] + m[:, 2, 1],
    }
    anti = (m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1])
    out = np.empty((m.shape[0], 4))
    rows = [
        (0.25 * s, sym[0, 1] / s, sym[0, 2] / s, anti[0] / s),
        (sym[0, 1] / s, 0.25 * s, sym[1, 2] / s, anti[1] / s),
        (sym[0, 2] / s, sym[1, 2] / s, 0.25 * s, anti[2] / s),
        (anti[0] / s, anti[1] / s, anti[2] / s, 0.25 * s),
    ]
    for case, values in enumerate(rows):
        pick = k == case
        out[pick] = np.stack(values, axis=1)[pick]
    out *= np.where(out[:, 3:] < 0.0, -1.0, 1.0)
    return out.reshape(r.shape[:-2] + (4,))
