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
import pytest
from scipy.linalg import expm

from support import central_difference
from rdsr_model.maths import lie

ANGLES = [
    0.0,
    1e-12,
    1e-9,
    1e-4,
    0.3,
    lie.SERIES_THRESHOLD * (1 - 1e-12),
    lie.SERIES_THRESHOLD * (1 + 1e-12),
    2.0,
    3.1,
    np.pi,
    4.5,
    7.0,
]


def twist(rng, angle):
    xi = rng.normal(size=6)
    xi[:3] *= angle / np.linalg.norm(xi[:3])
    return xi


def test_hat_ad_commutator_identity():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=6), rng.normal(size=6)
    ha, hb = lie.hat(a), lie.hat(b)
    assert np.allclose(lie.hat(lie.ad(a) @ b), ha @ hb - hb @ ha)


def test_ad_transpose_wrench():
    rng = np.random.default_rng(1)
    v, w = rng.normal(size=6), rng.normal(size=6)
    assert np.allclose(lie.ad(v).T @ w, lie.ad_transpose_wrench(w) @ v)


@pytest.mark.parametrize('angle', ANGLES)
def test_exp_matches_matrix_exponential(angle):
    xi = twist(np.random.default_rng(2), angle)
    assert np.allclose(lie.exp_se3(xi), expm(lie.hat(xi)), atol=1e-13, rtol=0)


def test_adjoint_identities():
    rng = np.random.default_rng(3)
    g = lie.exp_se3(rng.normal(size=6))
    h = lie.exp_se3(rng.normal(size=6))
    xi = rng.normal(size=6)
    assert np.allclose(lie.adjoint(g) @ lie.adjoint(h), lie.adjoint(g @ h))
    assert np.allclose(lie.adjoint_inverse(g), np.linalg.inv(lie.adjoint(g)))
    assert np.allclose(lie.inverse(g), np.linalg.inv(g))
    assert np.allclose(lie.hat(lie.adjoint(g) @ xi), g @ lie.hat(xi) @ np.linalg.inv(g))


@pytest.mark.parametrize('angle', ANGLES)
def test_tangent_operator_is_derivative_of_exp(angle):
    rng = np.random.default_rng(4)
    xi, d = twist(rng, angle), rng.normal(size=6)
    dexp = central_difference(lambda t: lie.exp_se3(xi + t[0] * d), np.zeros(1))[..., 0]
    lhs = np.linalg.inv(lie.exp_se3(xi)) @ dexp
    assert np.allclose(lhs, lie.hat(lie.tangent_operator(xi) @ d), atol=1e-8)


@pytest.mark.parametrize('angle', ANGLES)
def test_tangent_operator_matches_series(angle):
    xi = twist(np.random.default_rng(5), angle)
    a = -lie.ad(xi)
    series, term = np.zeros((6, 6)), np.eye(6)
    for k in range(60):
        series += term / np.prod(np.arange(1, k + 2, dtype=float))
        term = term @ a
    assert np.allclose(lie.tangent_operator(xi), series, atol=1e-12)


@pytest.mark.parametrize('angle', ANGLES)
def test_tangent_gradient_matches_central_differences(angle):
    rng = np.random.default_rng(6)
    xi, w, cols = twist(rng, angle), rng.normal(size=6), rng.normal(size=(6, 4))
    tangent = lie.TangentMap(xi[None])
    grad = tangent.gradient(w[None], cols[None])[0]
    fd = central_difference(lambda x: w @ lie.tangent_operator(x) @ cols, xi)
    assert np.allclose(grad, fd.T, atol=1e-8)


def test_series_and_closed_form_agree_at_the_switch():
    t = np.array([lie.SERIES_THRESHOLD])
    series = lie._horner(lie._TANGENT_SERIES, t**2)
    closed = lie._closed_form(t)
    assert np.allclose(series[:4], closed[:4], rtol=1e-13, atol=0)
    assert np.allclose(series[4:], closed[4:], rtol=1e-11, atol=0)
    assert np.allclose(
        lie._horner(lie._EXP_SERIES, t**2), lie._exp_closed_form(t), rtol=1e-15, atol=0
    )
    below, above = lie.SERIES_THRESHOLD * (1 - 1e-13), lie.SERIES_THRESHOLD * (1 + 1e-13)
    for angle_pair in [(below, above)]:
        xi = np.array([0.6, -0.8, 0.0, 0.3, 0.2, -0.1])
        ta = lie.tangent_operator(xi * angle_pair[0])
        tb = lie.tangent_operator(xi * angle_pair[1])
        assert np.max(np.abs(ta - tb)) < 1e-12


def test_exactly_zero_twist_is_finite():
    xi = np.zeros(6)
    assert np.array_equal(lie.exp_se3(xi), np.eye(4))
    assert np.array_equal(lie.tangent_operator(xi), np.eye(6))
    grad = lie.TangentMap(xi[None]).gradient(np.ones((1, 6)), np.ones((1, 6, 2)))
    assert np.all(np.isfinite(grad))


def test_matrix_to_quaternion_round_trips_every_case():
    from scipy.spatial.transform import Rotation

    from rdsr_model.maths.rotations import matrix_to_quaternion, quaternion_to_matrix

    rng = np.random.default_rng(8)
    quats = rng.normal(size=(200, 4))
    special = np.array(
        [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 0, 0]], float
    )
    quats = np.vstack([quats, special])
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    mats = Rotation.from_quat(quats).as_matrix()
    got = matrix_to_quaternion(mats)
    assert np.all(got[:, 3] >= 0)
    assert np.allclose(np.abs(np.sum(got * quats, axis=1)), 1.0, atol=1e-12)
    assert np.allclose([quaternion_to_matrix(q) for q in got], mats, atol=1e-12)
    assert matrix_to_quaternion(np.eye(3)).shape == (4,)


def test_compiled_matrix_to_quaternion_matches_numpy():
    pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')
    from scipy.spatial.transform import Rotation

    from rdsr_model.maths import rotations
    from rdsr_model.maths.rotations_numba import matrices_to_quaternions

    rng = np.random.default_rng(9)
    mats = Rotation.random(500, random_state=9).as_matrix()
    # Each of Shepperd's four branches, half turns, ties between diagonals, tiny angles.
    angles = np.r_[np.pi, np.pi - 1e-9, 1e-12, 0.5 * np.pi]
    axes = np.vstack([np.eye(3), [[1, 1, 0], [1, 1, 1]], rng.normal(size=(3, 3))])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    turns = Rotation.from_rotvec((angles[:, None, None] * axes[None]).reshape(-1, 3))
    mats = np.vstack([mats, turns.as_matrix(), np.eye(3)[None]]).reshape(13, -1, 3, 3)
    reference = rotations.matrix_to_quaternion_numpy(mats)
    compiled = np.empty((mats[..., 0, 0].size, 4))
    matrices_to_quaternions(mats.reshape(-1, 3, 3), compiled)
    assert np.max(np.abs(compiled.reshape(reference.shape) - reference)) <= 1e-12
    assert rotations.matrix_to_quaternion(mats).shape == (13, mats.shape[1], 4)
    if rotations.compiled_quaternions():
        assert np.max(np.abs(rotations.matrix_to_quaternion(mats) - reference)) <= 1e-12
