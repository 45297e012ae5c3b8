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

"""Contact sensing: one point force at an unknown place along the body."""

import functools

import numpy as np
import pytest

from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import sensor_lengths
from rdsr_model.gvs.scene import PointWrench, Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import LADDER
from rdsr_model.inverse import contact
from support import CONFIG

# The rods inextensible, as the truths here are (their springs have tests of their own).
ContactEstimator = functools.partial(contact.ContactEstimator, rod_compliance=False)

HANGING = (9.81, 0.0, 0.0)
S = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])


@pytest.fixture(scope='module')
def estimator():
    model = RobotModel(LADDER[2].apply(load_description(CONFIG / 'rdsr_two_module.yaml')))
    return ContactEstimator(model, HANGING)


def pressed(model, link, x, force):
    """Return the sensor lengths and rod forces under a point force at (link, x)."""
    problem = StaticsProblem(model, Scene(gravity=HANGING, point_wrenches=(
        PointWrench(link, x, np.r_[force, 0, 0, 0]),)))
    result = StaticsSolver(problem).solve(S).require()
    return sensor_lengths(model, result.q), result.rod_forces[problem.active_index], result


@pytest.mark.parametrize('link, x, force', [
    ('module_1', 0.083, [0.0, 1.0, 0.5]),
    ('module_2', 0.047, [0.2, -1.0, 1.0]),
    ('module_2', 0.126, [0.1, 0.6, -0.4]),
])
def test_noise_free_data_give_the_place_and_the_force_back(estimator, link, x, force):
    model = estimator.model
    lengths, rods, result = pressed(model, link, x, force)
    estimate = estimator.estimate(S, lengths, rods)
    place = model.link_start[[link_.name for link_ in model.links].index(link)] + x
    assert estimate.converged, estimate.reason
    # Between candidates 10 mm apart the profile's parabola is off by up to a few mm; the std
    # is what 0.1 mm of sensor noise leaves of the place (none here), 2-6 mm for 1 N.
    assert abs(estimate.arc_length - place) < 3e-3 and estimate.arc_length_std < 7e-3
    assert estimate.observable == (estimate.arc_length_std <= estimator.place_std)
    assert np.linalg.norm(estimate.force - force) < 0.03 * np.linalg.norm(force)
    spread = np.sqrt(np.trace(estimate.covariance)) / np.linalg.norm(force)
    assert estimate.force_observable == (spread <= 0.05) and spread < 0.2   # the rod forces
    backbone = estimator.sampler.poses(result.q)[0][:, :3, 3]
    truth = [np.interp(place, estimator.candidates, backbone[:, k]) for k in range(3)]
    assert np.linalg.norm(estimate.point - truth) < 2e-3
    again = estimator.estimate(S, lengths, rods, previous=estimate)     # warm
    assert again.converged and again.arc_length == pytest.approx(estimate.arc_length, abs=1e-4)


def test_a_force_too_small_to_bend_the_body_is_not_placed(estimator):
    lengths, _, _ = pressed(estimator.model, 'module_1', 0.08, [0.0, 0.005, 0.0])
    noisy = lengths + 1e-4 * np.random.default_rng(1).standard_normal(lengths.size)
    estimate = estimator.estimate(S, noisy)
    assert estimate.converged and not estimate.observable
    assert estimate.arc_length_std > estimator.place_std or np.any(
        np.abs(estimate.costs - estimate.costs.min()) < 4.0)


def test_the_candidates_cover_the_soft_links(estimator):
    model = estimator.model
    assert estimator.candidates[0] == pytest.approx(0.01)
    assert estimator.candidates[-1] == pytest.approx(model.total_length)
    assert np.all(np.diff(estimator.candidates) > 0)
    with pytest.raises(ValueError, match=r'spacing: 0.5 m; accepted range \[0.001, 0.1\]'):
        ContactEstimator(model, spacing=0.5)
