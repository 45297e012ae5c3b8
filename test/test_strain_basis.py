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

import numpy as np
from numpy.polynomial import legendre

from rdsr_model.maths.strain_basis import StrainBasis


def test_layout_and_scaling():
    basis = StrainBasis.from_orders(0.16, {'bend_z': 3, 'stretch': 0, 'bend_y': 1})
    assert basis.coordinate_names() == [
        'bend_y_0',
        'bend_y_1',
        'bend_z_0',
        'bend_z_1',
        'bend_z_2',
        'bend_z_3',
        'stretch_0',
    ]
    x = np.linspace(0, 0.16, 7)
    phi = basis.evaluate(x)
    assert phi.shape == (7, 6, 7)
    assert np.allclose(phi[:, 1, 0], 1 / 0.16)  # order-0 bending coordinate = total angle
    assert np.allclose(phi[:, 3, 6], 1.0)
    assert np.allclose(phi[:, 2, 5] * 0.16, legendre.legval(2 * x / 0.16 - 1, [0, 0, 0, 1]))
    assert np.count_nonzero(phi[:, [0, 4, 5], :]) == 0


def test_bending_angle_integrates_to_the_coordinate():
    basis = StrainBasis.from_orders(0.16, {'bend_y': 3})
    x, w = np.polynomial.legendre.leggauss(6)
    phi = basis.evaluate(0.08 * (x + 1))
    total = 0.08 * np.einsum('p,pa->a', w, phi[:, 1, :])
    assert np.allclose(total, [1, 0, 0, 0], atol=1e-15)
