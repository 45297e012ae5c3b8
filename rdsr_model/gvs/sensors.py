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

"""Predicted lengths and strains of the piecewise soft sensors, eq. (17) over each span."""

from __future__ import annotations

import numpy as np

from .model import RobotModel


def sensor_lengths(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """Lengths (m) of the sensors S1..Sn: each span integrated with its own Gauss points."""
    if model.sensor_paths is None:
        return np.zeros(0)
    return model.sensor_paths.lengths(q)


def sensor_strains(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """Engineering strains (l - l0) / l0, l0 the span length."""
    rest = model.sensor_rest_lengths
    return (sensor_lengths(model, q) - rest) / rest
