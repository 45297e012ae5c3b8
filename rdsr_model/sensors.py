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
