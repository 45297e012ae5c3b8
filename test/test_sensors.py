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

"""Sensor and rod path lengths (eq. 16-17 over each span)."""

import numpy as np

from rdsr_model.gvs.configurations import arc_strain
from rdsr_model.gvs.sampling import sensor_lengths, sensor_strains


def test_rest_lengths(two_module):
    assert np.allclose(sensor_lengths(two_module, np.zeros(two_module.dof)), 0.050)
    assert np.allclose(sensor_strains(two_module, np.zeros(two_module.dof)), 0.0, atol=1e-15)


def test_uniform_elongation_strains_every_sensor_alike(two_module):
    q = arc_strain(two_module, 0, 0.168, 0.0, 0.0)
    strains = sensor_strains(two_module, q)
    assert np.allclose(strains[:9], 0.05)
    assert np.allclose(strains[9:], 0.0, atol=1e-15)


def test_arc_bending_shortens_the_inner_sensor(two_module):
    angle, plane = 0.6, 0.0  # bend toward +y: rod 1 and its sensors are inside
    q = arc_strain(two_module, 0, 0.160, angle, plane)
    kappa = angle / 0.160
    r = 0.021
    expected = [(1 - kappa * r * np.cos(rod.angle - plane)) * 0.050 for rod in two_module.rods[:3]]
    assert np.allclose(sensor_lengths(two_module, q)[:9], np.repeat(expected, 3), atol=1e-15)
