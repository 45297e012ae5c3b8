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

"""The estimator core when the model is wrong: the consistency check and self-calibration."""

import numpy as np
import pytest
from support import Recorder
from test_estimator_core import CONFIG, F, joint_state, PARAMS, RODS, SENSORS

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.estimator_core import EstimatorCore
from rdsr_model.cores.pss_calibration import load_calibration, modulus_scales
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
from rdsr_model.gvs.sampling import sensor_lengths
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.yaml_config import ConfigError

TRUE_SCALE = np.array([1.15, 1.15])     # the robot's silicone, 15 % stiffer than described


def measured(core, rods, force, scale=TRUE_SCALE, rng=None):
    """Return the sensor lengths (with 0.1 mm noise given ``rng``) and rod forces of a truth."""
    model = core.estimator.model
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], tip_wrench=np.r_[force, 0, 0, 0]))
    problem.set_modulus_scale(scale)
    result = StaticsSolver(problem).solve(rods).require()
    lengths = sensor_lengths(model, result.q)
    if rng is not None:
        lengths = lengths + 1e-4 * rng.standard_normal(lengths.size)
    return lengths, result.rod_forces[problem.active_index]


def estimate(core, stamp, rods, lengths, forces=None):
    """Give a command, rod forces (if any) and a measurement; return the status and values."""
    out = core.publish
    core.on_rod_lengths(joint_state(stamp, RODS, position=rods))
    if forces is not None:
        assert core.on_rod_forces(joint_state(stamp, RODS, effort=forces))
    assert core.on_measured(joint_state(stamp, SENSORS, position=lengths))
    return out.status(out.take())


def test_a_model_that_does_not_fit_is_flagged_and_the_estimated_modulus_fits():
    """The modulus taken as exact, 6 % off, with rod forces: inconsistent; estimated: fits."""
    rods, force = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340]), [0.3, 0.6, -0.4]
    exact = EstimatorCore(F, Recorder(), {**PARAMS, 'modulus_std': 0.0})
    lengths, forces = measured(exact, rods, force, [1.06, 1.06], np.random.default_rng(1))
    level, message, values = estimate(exact, 1, rods, lengths, forces)
    assert level == msgs.WARN and message.startswith('estimate inconsistent: normalised misfit')
    assert exact.last_good is not None and not exact.last_good.consistent      # still a fit
    assert float(values['normalised_misfit']) > 3 and values['consistent'] == 'False'
    assert (exact.inconsistent, exact.implausible) == (1, 0)
    free = EstimatorCore(F, Recorder(), PARAMS)
    rng = np.random.default_rng(1)
    lengths, forces = measured(free, rods, force, rng=rng)
    forces = forces + 0.05 * rng.standard_normal(forces.size)
    level, message, values = estimate(free, 1, rods, lengths, forces)
    assert level == msgs.OK and free.last_good.consistent, message
    assert 0.3 < float(values['normalised_misfit']) < 2.0
    low, high = (float(v) for v in values['modulus_interval_module_2'].split())
    assert low < TRUE_SCALE[1] < high and high - low < 0.2
    assert np.allclose(free.last_good.wrench[:3], force, atol=0.05)


def test_over_noisy_data_the_normalised_misfit_is_about_one():
    """chi-square over its degrees of freedom: mean 1 over 30 noisy measurements, all pass."""
    core = EstimatorCore(F, Recorder(), PARAMS)
    rods, rng = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340]), np.random.default_rng(2)
    misfits = []
    for k in range(30):
        lengths, forces = measured(core, rods, [0.3, 0.6, -0.4], np.ones(2), rng)
        forces = forces + 0.05 * rng.standard_normal(forces.size)
        level, _, values = estimate(core, k + 1, rods, lengths, forces)
        assert level == msgs.OK and values['consistent'] == 'True'
        misfits.append(float(values['normalised_misfit']))
    # 24 data: the mean of 30 chi-square / dof has a std of sqrt(2 / 24 / 30) ~ 0.05.
    assert 0.8 < np.mean(misfits) < 1.2, np.mean(misfits)


@pytest.fixture
def calibration(tmp_path):
    path = tmp_path / 'cal.yaml'
    path.write_text((CONFIG / 'pss_calibration.yaml').read_text())
    return path


def learn(core, steps, seed=3):
    """Feed noisy measurements with rod forces over random configurations and loads."""
    rng = np.random.default_rng(seed)
    model = core.estimator.model
    for k in range(steps):
        rods = arc_rod_lengths(model, random_arcs(model, rng))
        direction = rng.standard_normal(3)
        force = rng.uniform(0.0, 2.0) * direction / np.linalg.norm(direction)
        lengths, forces = measured(core, rods, force, rng=rng)
        estimate(core, (k + 1) * 10**9, rods, lengths, forces + 0.05 * rng.standard_normal(6))


def test_self_calibration_learns_the_modulus_and_records_it(calibration):
    params = {**PARAMS, 'calibration': str(calibration), 'self_calibration': True,
              'self_calibration_gain': 0.1, 'self_calibration_period': 5.0}
    core = EstimatorCore(F, Recorder(), params)
    learn(core, 40)
    assert core.learned >= 30
    assert np.all(np.abs(np.log(core.modulus_prior / TRUE_SCALE)) < 0.03), core.modulus_prior
    recorded = load_calibration(calibration)
    assert recorded.modulus.keys() == {'module_1', 'module_2'}
    assert np.all(np.abs(np.log(modulus_scales(calibration, ('module_1', 'module_2'))
                                / TRUE_SCALE)) < 0.04)
    later = EstimatorCore(F, Recorder(), {**PARAMS, 'calibration': str(calibration)})
    assert np.array_equal(later.modulus_prior, [recorded.modulus['module_1'],
                                                recorded.modulus['module_2']])
    assert later.learned == 0           # read, not learning: self_calibration is off


def test_without_self_calibration_the_prior_stays(calibration):
    core = EstimatorCore(F, Recorder(), {**PARAMS, 'calibration': str(calibration)})
    learn(core, 5)
    assert np.array_equal(core.modulus_prior, [1.0, 1.0]) and core.learned == 0
    assert 'modulus' not in calibration.read_text()


@pytest.mark.parametrize('section, fragment', [
    ('  modulus:\n    scales: {module_1: 20.0}\n',
     r'modulus.scales.module_1: 20.0 .*\[0.1, 10\]'),
    ('  modulus:\n    scales: [1.0]\n', 'modulus.scales: expected a mapping'),
    ('  modulus:\n    scales: {module_3: 1.1}\n',
     'modulus scale of module_3, not a module of the robot'),
])
def test_a_bad_recorded_modulus_is_rejected_naming_it(calibration, section, fragment):
    calibration.write_text(calibration.read_text() + section)
    with pytest.raises(ConfigError, match=fragment):
        EstimatorCore(F, Recorder(), {**PARAMS, 'calibration': str(calibration)})
