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
Compiled ``rotations.matrix_to_quaternion`` (numba), matrix by matrix.

The same Shepperd's method as the numpy version, which stays the reference and the
fallback (test_rotations checks that the two agree): the same row of M = 4 q q^T (the
first largest diagonal), divided by twice the square root of its diagonal, w >= 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model='numpy')
def matrices_to_quaternions(r, out):
    """Set out[i] = (x, y, z, w) of each rotation matrix r[i] (r: (n, 3, 3), out: (n, 4))."""
    m = np.empty(4)
    for i in range(r.shape[0]):
        r00, r01, r02 = r[i, 0, 0], r[i, 0, 1], r[i, 0, 2]
        r10, r11, r12 = r[i, 1, 0], r[i, 1, 1], r[i, 1, 2]
        r20, r21, r22 = r[i, 2, 0], r[i, 2, 1], r[i, 2, 2]
        d0 = 1 + r00 - r11 - r22
        d1 = 1 - r00 + r11 - r22
        d2 = 1 - r00 - r11 + r22
        d3 = 1 + r00 + r11 + r22
        k, big = 0, d0
        if d1 > big:
            k, big = 1, d1
        if d2 > big:
            k, big = 2, d2
        if d3 > big:
            k, big = 3, d3
        s01, s02, s12 = r01 + r10, r02 + r20, r12 + r21
        a0, a1, a2 = r21 - r12, r02 - r20, r10 - r01
        if k == 0:
            m[0], m[1], m[2], m[3] = d0, s01, s02, a0
        elif k == 1:
            m[0], m[1], m[2], m[3] = s01, d1, s12, a1
        elif k == 2:
            m[0], m[1], m[2], m[3] = s02, s12, d2, a2
        else:
            m[0], m[1], m[2], m[3] = a0, a1, a2, d3
        scale = 2.0 * np.sqrt(max(big, 1e-300))
        sign = -1.0 if m[3] / scale < 0.0 else 1.0
        for j in range(4):
            out[i, j] = m[j] / scale * sign
