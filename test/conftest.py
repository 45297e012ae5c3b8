import pathlib

import numpy as np
import pytest

from rdsr_model.description import load_description
from rdsr_model.model import RobotModel

CONFIG = pathlib.Path(__file__).resolve().parent.parent / 'config'


@pytest.fixture(scope='session')
def two_module():
    return RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml'))


@pytest.fixture(scope='session')
def one_module():
    return RobotModel(load_description(CONFIG / 'rdsr_one_module.yaml'))


def central_difference(f, x, eps=1e-6):
    """Columns df/dx_i by central differences."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * eps))
    return np.stack(cols, axis=-1)
