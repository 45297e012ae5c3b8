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

"""The estimator core's sensed state: the model's shape, tip and sensors at the estimate."""

import functools

import numpy as np
import pytest
from support import Recorder
from rosbags.typesys import Stores, get_typestore
from test_estimator_core import (joint_state, LOAD, measurement, PARAMS, RODS, S, SENSED,
                                 SENSORS)

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.estimator_core import EstimatorCore
from rdsr_model.cores.model_core import ModelCore
from rdsr_model.gvs.sampling import sensor_lengths, strains_of
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.inverse.statics import rotation_vector
from rdsr_model.inverse import tip_load
from rdsr_model.inverse.tip_load import EstimatorOptions, WRENCH_NAMES

# The rods inextensible, as the truths here are (their springs have tests of their own).
TipLoadEstimator = functools.partial(tip_load.TipLoadEstimator, rod_compliance=False)

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
TIGHT = {**PARAMS, 'solver_tolerance': 1e-14}


@pytest.fixture(scope='module')
def estimated():
    """Return a core, its outputs and the measured lengths, after one estimate at LOAD."""
    out = Recorder()
    core = EstimatorCore(F, out, TIGHT)
    lengths, _ = measurement(core, LOAD)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(7 * 10**8 + 3, SENSORS, position=lengths))
    return core, dict(out.take()), lengths


def test_the_sensed_state_goes_with_the_estimate(estimated):
    core, items, lengths = estimated
    q = core.last_good.result.q
    stamped = [items[topic] for topic in SENSED if topic != '/tf'] + items['/tf'].transforms
    assert all(msgs.stamp_ns(msg) == 7 * 10**8 + 3 for msg in stamped)
    for topic in ('backbone/estimated', 'tip_pose/estimated'):
        assert items[topic].header.frame_id == items['tip_wrench/estimated'].header.frame_id
    backbone = [msgs.read_pose(p) for p in items['backbone/estimated'].poses]
    assert len(backbone) == 34 and np.allclose(backbone[0], np.eye(4))
    tip = msgs.read_pose(items['tip_pose/estimated'].pose.pose)
    assert np.allclose(tip, core.sampler.poses(q)[1]) and np.allclose(tip, backbone[-1])
    frames = {t.child_frame_id: t for t in items['/tf'].transforms}
    assert list(frames) == ['rdsr_sensed_module_1', 'rdsr_sensed_module_2', 'rdsr_sensed_tip']
    where = frames['rdsr_sensed_tip'].transform.translation
    assert frames['rdsr_sensed_tip'].header.frame_id == 'base_link'
    assert np.allclose([where.x, where.y, where.z], tip[:3, 3])
    fitted = msgs.values_by_name(items['pss_lengths/fitted'], SENSORS)
    assert np.allclose(fitted, lengths, atol=1e-9)        # noise-free data: fitted exactly
    strains = msgs.values_by_name(items['pss_strains/estimated'], SENSORS)
    assert np.array_equal(strains, strains_of(core.estimator.model, fitted))
    assert np.any(np.abs(strains) > 1e-3)


def test_the_residual_is_measured_minus_offsets_minus_fitted():
    out = Recorder()
    core = EstimatorCore(F, out, PARAMS)
    core.offsets = np.random.default_rng(3).normal(scale=2e-4, size=18)
    lengths, _ = measurement(core, LOAD, core.offsets)
    measured = lengths + np.random.default_rng(5).normal(scale=1e-4, size=18)
    keep = [i for i in range(18) if i != 6]         # S7 left out
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(2, [SENSORS[i] for i in keep], position=measured[keep]))
    items = dict(out.take())
    fitted = msgs.values_by_name(items['pss_lengths/fitted'], SENSORS)
    residual = np.array(items['pss_lengths/residual'].position)
    assert items['pss_lengths/residual'].name == SENSORS and np.isnan(residual[6])
    assert np.array_equal(residual[keep], measured[keep] - core.offsets[keep] - fitted[keep])
    assert np.all(np.isfinite(fitted)) and 3e-5 < np.std(residual[keep]) < 3e-4


def test_the_backbone_is_the_model_node_s_at_the_estimated_load(estimated):
    core, items, _ = estimated
    out = Recorder()
    model = ModelCore(F, out, {'strains': 'medium', 'gravity_enabled': True,
                               'solver_tolerance': 1e-14, 'solve_time_budget': 0.0,
                               'rod_compliance': 'off'})
    wrench = msgs.read_wrench(items['tip_wrench/estimated'])[1]
    assert model.on_tip_wrench(msgs.wrench_stamped(F, 7 * 10**8, 'base_link', wrench))
    assert model.on_rod_lengths(joint_state(7 * 10**8 + 3, RODS, position=S))
    predicted = dict(out.take())
    ours = [msgs.read_pose(p) for p in items['backbone/estimated'].poses]
    theirs = [msgs.read_pose(p) for p in predicted['backbone'].poses]
    assert np.max(np.abs(np.array(ours) - np.array(theirs))) < 1e-12
    assert np.max(np.abs(msgs.read_pose(items['tip_pose/estimated'].pose.pose)
                         - msgs.read_pose(predicted['tip_pose'].pose))) < 1e-12
    assert np.max(np.abs(msgs.values_by_name(items['pss_lengths/fitted'], SENSORS)
                         - msgs.values_by_name(predicted['pss_lengths/predicted'], SENSORS))
                  ) < 1e-12


def tip_of(estimator, parameters):
    """
    Return the tip pose (4, 4) of a whole statics solve at the command S.

    ``parameters``: the tip wrench, then the logarithms of the modulus scales.
    """
    problem = StaticsProblem(estimator.model, Scene(gravity=[9.81, 0, 0],
                                                    tip_wrench=parameters[:6]))
    problem.set_modulus_scale(np.exp(parameters[6:]))
    result = StaticsSolver(problem, estimator.solver.options).solve(S).require()
    return estimator.kinematics.pose_and_jacobian(result.q)[0]


def finite_sensitivity(estimator, estimate, columns, steps=(1e-4,) * 3 + (1e-5,) * 5):
    """Return d(tip position, rotation vector)/d(wrench, e) by central differences of solves."""
    parameters = np.r_[estimate.wrench, np.log(estimate.modulus_scale)]
    out = np.zeros((6, 8))
    for i in columns:
        step = np.zeros(8)
        step[i] = steps[i]
        plus, minus = tip_of(estimator, parameters + step), tip_of(estimator,
                                                                   parameters - step)
        out[:, i] = np.r_[plus[:3, 3] - minus[:3, 3],
                          rotation_vector(plus[:3, :3] @ minus[:3, :3].T)] / (2 * steps[i])
    return out


def test_the_tip_sensitivity_is_that_of_whole_solves():
    """Fitted to 1e-9 N, the estimate's dx/dz are at the estimate: the tip's as a solve's."""
    model = EstimatorCore(F, Recorder(), PARAMS).estimator.model
    options = EstimatorOptions(unknowns=WRENCH_NAMES, step_tolerance=1e-9,
                               relative_tolerance=1e-9)
    estimator = TipLoadEstimator(model, [9.81, 0, 0], 'base', SolverOptions(tolerance=1e-14),
                                 options)
    wrench = LOAD + [0, 0, 0, 0.01, -0.02, 0.005]       # N m: the moment too
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], tip_wrench=wrench))
    measured = sensor_lengths(model, StaticsSolver(problem).solve(S).require().q)
    estimate = estimator.estimate(S, measured)
    assert estimate.converged and np.allclose(estimate.wrench, wrench, atol=1e-3)   # prior
    finite = finite_sensitivity(estimator, estimate, range(8))
    assert np.max(np.abs(estimate.tip_sensitivity - finite)) < 1e-6 * np.max(np.abs(finite))


def test_the_tip_covariance_is_the_wrench_s_propagated(estimated):
    """Published: S C S^T, S within 2e-3 of the solves' (the fit's rows, a short step back)."""
    core, items, _ = estimated
    estimate = core.last_good
    finite = finite_sensitivity(core.estimator, estimate, [0, 1, 2, 6, 7])
    assert np.all(estimate.tip_sensitivity[:, 3:6] == 0.0)    # the force and the moduli
    assert np.max(np.abs(estimate.tip_sensitivity - finite)) < 2e-3 * np.max(np.abs(finite))
    published = np.array(items['tip_pose/estimated'].pose.covariance).reshape(6, 6)
    expected = finite @ estimate.joint_covariance @ finite.T
    assert np.max(np.abs(published - expected)) < 5e-3 * np.max(np.abs(expected))
    assert np.array_equal(published, estimate.tip_covariance.reshape(-1).reshape(6, 6))
    assert np.all(np.diag(published)[:3] > 1e-10)


def test_the_tip_scatter_over_sensor_noise_is_the_covariance_s():
    """With the moduli taken as exact: with them estimated the prior shrinks the scatter."""
    out = Recorder()
    core = EstimatorCore(F, out, {**TIGHT, 'modulus_std': 0.0})
    lengths, _ = measurement(core, LOAD)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(2, SENSORS, position=lengths))
    rng = np.random.default_rng(11)
    covariance = core.last_good.tip_covariance
    inverse = np.linalg.pinv(covariance, rcond=1e-9)
    mean = core.sampler.poses(core.last_good.result.q)[1]
    distances = []
    for k in range(40):
        noisy = lengths + 1e-4 * rng.standard_normal(18)    # sensor_noise: 1e-4 m
        assert core.on_measured(joint_state(10**9 + k, SENSORS, position=noisy))
        tip = core.sampler.poses(core.last_good.result.q)[1]
        d = np.r_[tip[:3, 3] - mean[:3, 3], rotation_vector(tip[:3, :3] @ mean[:3, :3].T)]
        distances.append(d @ inverse @ d)
    # Of rank 3 (the force is estimated): a chi-square of 3 degrees of freedom, mean 3 (std of
    # the mean of 40: 0.39).
    assert np.linalg.matrix_rank(covariance, tol=1e-9 * np.max(covariance)) == 3
    assert 1.8 < np.mean(distances) < 4.5, np.mean(distances)


def test_a_failed_estimate_publishes_no_sensed_state():
    out = Recorder()
    core = EstimatorCore(F, out, PARAMS)
    lengths, _ = measurement(core, LOAD)
    rest = core.estimator.model.rod_paths.rest
    core.on_rod_lengths(joint_state(1, RODS, position=rest * [0.5, 2.0, 2.0, 0.5, 2.0, 2.0]))
    assert not core.on_measured(joint_state(2, SENSORS, position=lengths))
    items = out.take()
    assert [t for t, _ in items] == ['/diagnostics'] and 'failed' in core.last_error
