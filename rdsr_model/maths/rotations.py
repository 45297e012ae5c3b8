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

import os

import numpy as np


def _load_kernel():
    """Return the compiled matrix-to-quaternion kernel, or None without numba."""
    try:
        from .rotations_numba import matrices_to_quaternions
    except ImportError:
        return None
    return matrices_to_quaternions


_KERNEL = _load_kernel() if os.environ.get('RDSR_MODEL_NUMBA', '1') != '0' else None


def compiled_quaternions() -> bool:
    """Return whether ``matrix_to_quaternion`` runs compiled (numba present, not disabled)."""
    return _KERNEL is not None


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

    Compiled when numba is present (unless RDSR_MODEL_NUMBA=0), else
    :func:`matrix_to_quaternion_numpy`, the reference; both give the same numbers.
    """
    if _KERNEL is None:
        return matrix_to_quaternion_numpy(r)
    r = np.asarray(r, dtype=float)
    flat = np.ascontiguousarray(r.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], 4))
    _KERNEL(flat, out)
    return out.reshape(r.shape[:-2] + (4,))


def matrix_to_quaternion_numpy(r: np.ndarray) -> np.ndarray:
    """
    Convert rotation matrices (..., 3, 3) to quaternions (..., 4) x, y, z, w; numpy only.

    Shepperd's method, vectorised: the symmetric matrix M = 4 q q^T has the diagonal
    (1 + r00 - r11 - r22, ..., 1 + trace) and off-diagonals r_ij + r_ji and r_kj - r_jk, all
    linear in r; each matrix's q is the row of M with the largest diagonal, divided by twice
    its square root, so the result is accurate for every rotation.
    """
    r = np.asarray(r, dtype=float)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r.reshape(-1, 9).T
    diagonal = np.array([1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22,
                         1 + r00 + r11 + r22])
    s01, s02, s12 = r01 + r10, r02 + r20, r12 + r21
    a0, a1, a2 = r21 - r12, r02 - r20, r10 - r01
    m = np.array([[diagonal[0], s01, s02, a0], [s01, diagonal[1], s12, a1],
                  [s02, s12, diagonal[2], a2], [a0, a1, a2, diagonal[3]]])
    k, n = np.argmax(diagonal, axis=0), np.arange(diagonal.shape[1])
    q = m[k, :, n] / (2.0 * np.sqrt(np.maximum(diagonal[k, n], 1e-300)))[:, None]
    q *= np.where(q[:, 3:] < 0.0, -1.0, 1.0)
    return q.reshape(r.shape[:-2] + (4,))
