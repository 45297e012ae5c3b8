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

"""Rod and sensor path lengths, B = dl/dq and d(Bu)/dq (eqs. 10, 14, 16-17)."""

import numpy as np
import pytest

from support import central_difference
from rdsr_model.gvs.configurations import arc_strain


@pytest.mark.parametrize('angle, plane', [(0.4, 0.0), (1.1, 2.0), (2.5, -0.7)])
def test_rod_lengths_of_a_constant_curvature_arc(two_module, angle, plane):
    """On an arc of curvature k toward n, a rod at offset d is (1 - k n.d) times as long."""
    q = arc_strain(two_module, 0, 0.160, angle, plane)
    toward = np.array([0.0, np.cos(plane), np.sin(plane)])
    lengths = two_module.rod_paths.lengths(q)
    for k, rod in enumerate(two_module.rods):
        inner = 0.160 * (1.0 - angle / 0.160 * toward @ rod.offset)
        expected = inner if rod.link == 0 else inner + 0.010 + 0.160
        assert lengths[k] == pytest.approx(expected, abs=1e-14)


@pytest.mark.parametrize('compiled', [False, True], ids=['numpy', 'compiled'])
@pytest.mark.parametrize('strains', ['paper', 'full'])
def test_rod_length_jacobian_and_hessian(two_module, strains, compiled, monkeypatch):
    """Against differences; the full strains' Hessian is assembled by link, also forced dense."""
    from rdsr_model.gvs import actuation, kinematics
    from rdsr_model.gvs.model import RobotModel
    from rdsr_model.gvs.strain_presets import ladder_of

    if compiled and not kinematics.compiled_available():
        pytest.skip('numba not installed: only the numpy path runs')
    model = RobotModel(ladder_of(strains)[0].apply(two_module.description))
    rng = np.random.default_rng(0)
    q = rng.normal(size=model.dof) * 0.3
    forces = rng.normal(size=6)
    paths = model.rod_paths
    assert len(paths.blocks) == (1 if strains == 'paper' else 2)     # dense while small
    with kinematics.compiled_kernels(compiled):
        _, dl, cache = paths.lengths_and_jacobian(q)
        assert np.allclose(dl, central_difference(paths.lengths, q), atol=1e-9)
        hess = paths.force_hessian(forces, cache)
        fd = central_difference(lambda y: paths.lengths_and_jacobian(y)[1].T @ forces, q)
        assert np.allclose(hess, fd, atol=1e-8)
        assert np.allclose(hess, hess.T)
        expected = paths.lengths(q), dl, hess
    dense_or_blocked = []
    for limit in (np.inf, 0):             # all dense, all by link (the numpy code)
        monkeypatch.setattr(actuation, 'DENSE_HESSIAN', limit)
        monkeypatch.setattr(actuation, 'DENSE_TANGENTS', limit)
        other = RobotModel(model.description).rod_paths
        assert other.blocked == (limit == 0) and len(other.blocks) == (1 if limit else 2)
        with kinematics.compiled_kernels(False):
            lengths, jacobian, cache = other.lengths_and_jacobian(q)
            dense_or_blocked.append((lengths, jacobian, other.force_hessian(forces, cache)))
    for got in dense_or_blocked:
        for value, reference in zip(got, expected):
            assert np.allclose(value, reference, rtol=0, atol=1e-14)


def test_path_quadratures_are_converged(two_module, monkeypatch):
    """Default Gauss points per sensor span and per link against four times as many."""
    from rdsr_model.gvs import model as model_module
    from rdsr_model.gvs.sampling import sensor_lengths

    q = np.random.default_rng(1).normal(size=two_module.dof) * 0.5
    monkeypatch.setattr(
        model_module, 'PATH_POINTS_PER_SENSOR', 4 * model_module.PATH_POINTS_PER_SENSOR
    )
    monkeypatch.setattr(
        model_module, 'PATH_POINTS_PER_LINK', 4 * model_module.PATH_POINTS_PER_LINK
    )
    fine = model_module.RobotModel(two_module.description)
    assert np.allclose(sensor_lengths(fine, q), sensor_lengths(two_module, q), atol=1e-9)
    assert np.allclose(fine.rod_paths.lengths(q), two_module.rod_paths.lengths(q), atol=1e-9)
