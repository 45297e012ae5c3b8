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

"""The tip-load estimator core with rosbags message classes (no ROS needed)."""

import numpy as np
import pytest
from support import kernels_loaded_by, Recorder
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.estimator_core import EstimatorCore
from rdsr_model.cores.pss_calibration import load_calibration
from rdsr_model.gvs.yaml_config import ConfigError
from rdsr_model.gvs.sampling import sensor_lengths
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.resources import config_path

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
RODS = [f'rod_{i}' for i in range(1, 7)]
SENSORS = [f'S{i}' for i in range(1, 19)]
S = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
LOAD = np.array([0.4, 1.1, -0.7, 0, 0, 0])
PARAMS = {'gravity_enabled': True, 'diagnostics_period': 0.0, 'solve_time_budget': 0.0,
          'estimate_time_budget': 0.0, 'rod_compliance': 'off'}     # as the truths here
CONFIG = config_path('pss_calibration.yaml').parent
SENSED = ('backbone/estimated', 'tip_pose/estimated', '/tf', 'pss_lengths/fitted',
          'pss_lengths/residual', 'pss_strains/estimated')


@pytest.fixture
def core():
    out = Recorder()
    return EstimatorCore(F, out, PARAMS), out


def measurement(core, wrench, offsets=0.0):
    """Return the sensor lengths and rod forces the estimator's own model gives for a load."""
    model = core.estimator.model
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], tip_wrench=wrench))
    result = StaticsSolver(problem).solve(S).require()
    return sensor_lengths(model, result.q) + offsets, result.rod_forces


def joint_state(stamp, names, **fields):
    return msgs.joint_state(F, stamp, names, **fields)


def test_an_estimate_is_published_with_its_covariance(core):
    core, out = core
    lengths, _ = measurement(core, LOAD)
    assert core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(5 * 10**8, SENSORS, position=lengths))
    items = out.take()
    assert [t for t, _ in items] == ['tip_wrench/estimated', 'tip_wrench/estimated/covariance',
                                     *SENSED, 'body_modulus/estimated', '/diagnostics']
    moduli = items[-2][1]       # a plausible, consistent estimate's, by module
    assert list(moduli.name) == ['module_1', 'module_2']
    assert np.array_equal(msgs.values_by_name(moduli, ['module_1', 'module_2']),
                          core.last_good.modulus_scale)
    wrench = items[0][1]
    assert msgs.stamp_ns(wrench) == 5 * 10**8 and wrench.header.frame_id == 'base_link'
    frame, values = msgs.read_wrench(wrench)
    assert np.allclose(values, LOAD, atol=1e-3)
    covariance = items[1][1]
    assert [(d.label, d.size, d.stride) for d in covariance.layout.dim] == [
        ('row', 6, 36), ('column', 6, 6)]
    matrix = np.array(covariance.data).reshape(6, 6)
    assert np.allclose(matrix, core.last_good.covariance) and np.all(matrix[3:, :] == 0.0)
    level, message, values = out.status(items)
    assert level == msgs.OK and message == 'estimated' and values['weak'] == 'none'
    assert float(values['std_fy']) == pytest.approx(np.sqrt(matrix[1, 1]), rel=1e-3)


def test_rod_forces_join_the_data_while_fresh(core):
    core, out = core
    lengths, forces = measurement(core, LOAD)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    core.on_measured(joint_state(2, SENSORS, position=lengths))
    alone = np.sqrt(np.diag(core.last_good.covariance))
    assert core.on_rod_forces(joint_state(3, RODS[::-1], effort=forces[::-1]))
    core.on_measured(joint_state(4, SENSORS, position=lengths))
    both = np.sqrt(np.diag(core.last_good.covariance))
    assert np.all(both[:3] < alone[:3]) and out.status(out.take())[2]['rod_forces'] == 'True'
    core.on_measured(joint_state(4 + 10**9, SENSORS, position=lengths))     # 1 s later: stale
    assert np.allclose(np.sqrt(np.diag(core.last_good.covariance))[:3], alone[:3], rtol=1e-3)


def test_a_tare_removes_the_offsets(core):
    core, out = core
    offsets = np.random.default_rng(4).normal(scale=5e-4, size=18)
    unloaded, _ = measurement(core, None, offsets)
    loaded, _ = measurement(core, LOAD, offsets)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(2, SENSORS, position=loaded))
    items = out.take()
    level, message, _ = out.status(items)          # offsets the model cannot explain
    assert level == msgs.WARN and message.startswith('estimate implausible: the data misfit')
    assert not np.allclose(msgs.read_wrench(items[0][1])[1], LOAD, atol=0.05)
    assert 'body_modulus/estimated' not in [t for t, _ in items]     # not a model that fits
    assert core.last_good is None                  # not a warm start
    assert (core.estimated, core.implausible) == (1, 1)
    core.on_tare(F.new('std_msgs/msg/Empty'))
    core.on_measured(joint_state(3, SENSORS, position=unloaded))
    assert any('tared' in s.message for t, m in out.take() if t == '/diagnostics'
               for s in m.status)
    assert np.allclose(core.last_good.wrench, 0.0, atol=1e-6)
    core.on_measured(joint_state(4, SENSORS, position=loaded))
    assert np.allclose(core.last_good.wrench, LOAD, atol=1e-3)


def test_a_measurement_without_some_channels_is_used(core):
    core, out = core
    lengths, _ = measurement(core, LOAD)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    keep = [i for i in range(18) if i not in (4, 11)]      # the sensor node left S5, S12 out
    assert core.on_measured(joint_state(2, [SENSORS[i] for i in keep], position=lengths[keep]))
    assert np.allclose(core.last_good.wrench, LOAD, atol=1e-3)
    assert out.status(out.take())[2]['left_out'] == 'S5 S12'
    core.on_tare(F.new('std_msgs/msg/Empty'))        # a tare without S5 keeps S5's offset
    unloaded, _ = measurement(core, None)
    core.on_measured(joint_state(3, SENSORS[1:], position=unloaded[1:]))
    assert np.isfinite(core.offsets).all() and core.offsets[0] == 0.0


@pytest.mark.parametrize('handler, msg, fragment', [
    ('on_measured', joint_state(2, [], position=np.zeros(0)),
     'pss_lengths/measured rejected: name: unknown [], missing'),
    ('on_measured', joint_state(2, SENSORS + ['S19'], position=np.full(19, 0.05)),
     "pss_lengths/measured rejected: name: unknown ['S19']"),
    ('on_measured', joint_state(2, SENSORS, position=np.r_[np.nan, np.full(17, 0.05)]),
     'pss_lengths/measured rejected: position[S1]: not a finite number'),
    ('on_rod_lengths', joint_state(2, RODS + ['rod_7'], position=np.full(7, 0.2)),
     "rod_lengths rejected: name: unknown ['rod_7']"),
    ('on_rod_lengths', joint_state(2, RODS, position=np.full(6, 5.0)),
     'rod_lengths rejected: rod_lengths[rod_1]: 5.0 m outside the accepted range'),
    ('on_measured', joint_state(2, SENSORS, position=np.r_[0.2, np.full(17, 0.05)]),
     'pss_lengths/measured rejected: position[S1]: 0.2 m outside the plausible range'),
    ('on_rod_forces', joint_state(2, RODS, effort=np.full(5, 1.0)),
     'rod_forces/measured rejected: effort: 5 values for 6 names'),
])
def test_bad_input_is_reported_and_changes_no_later_estimate(core, handler, msg, fragment):
    core, out = core
    lengths, _ = measurement(core, LOAD)
    fresh = EstimatorCore(F, Recorder(), PARAMS)
    for c in (core, fresh):
        c.on_rod_lengths(joint_state(1, RODS, position=S))
    assert not getattr(core, handler)(msg)
    items = out.take()
    assert [t for t, _ in items] == ['/diagnostics']       # no estimate, no sensed state
    messages = [s.message for t, m in items for s in m.status]
    assert any(fragment in m for m in messages), messages
    for c in (core, fresh):
        assert c.on_measured(joint_state(5, SENSORS, position=lengths))
    assert np.array_equal(core.last_good.wrench, fresh.last_good.wrench)


@pytest.mark.parametrize('rod, force, parameters', [
    ('rod_1', 1e6, {}), ('rod_2', 1e300, {}), ('rod_3', -1e6, {}), ('rod_4', 30.5, {}),
    ('rod_5', -24.9, {}), ('rod_6', 20.5, {'max_rod_force': 20.0}),
    ('rod_6', -24.9, {'max_rod_force': 100.0}),
])
def test_implausible_rod_forces_are_rejected_and_the_good_ones_kept(core, rod, force,
                                                                    parameters):
    core, out = core
    lengths, forces = measurement(core, LOAD)
    fresh = EstimatorCore(F, Recorder(), PARAMS)
    for c in (core, fresh):
        assert c.set_parameters(parameters) == (True, '')
        c.on_rod_lengths(joint_state(1, RODS, position=S))
        assert c.on_rod_forces(joint_state(2, RODS, effort=forces))
    bad = forces.copy()
    bad[RODS.index(rod)] = force
    assert not core.on_rod_forces(joint_state(3, RODS, effort=bad))
    largest = parameters.get('max_rod_force', 30.0)
    high, low = f'{largest:.6g}', f'{-min(largest, 24.8369):.6g}'     # buckling: 24.84 N
    assert core.last_error == (
        f'rod_forces/measured rejected: effort[{rod}]: {force!r} N outside the plausible range '
        f"[{low}, {high}] N (max_rod_force {largest:g} N; a push at most the rod's buckling "
        'load in its channel)')
    for c in (core, fresh):      # the good forces, as if the bad ones never came
        assert c.on_measured(joint_state(4, SENSORS, position=lengths))
    assert np.array_equal(core.last_good.wrench, fresh.last_good.wrench)
    assert np.array_equal(core.last_good.covariance, fresh.last_good.covariance)
    assert out.status(out.take())[2]['rod_forces'] == 'True'


def test_a_tare_is_taken_only_with_a_good_estimate(core):
    core, out = core
    unloaded, unloaded_forces = measurement(core, None)
    loaded, forces = measurement(core, LOAD)
    fresh = EstimatorCore(F, Recorder(), PARAMS)
    for c in (core, fresh):
        c.on_rod_lengths(joint_state(1, RODS, position=S))
        assert c.on_rod_forces(joint_state(2, RODS, effort=forces))
        assert c.on_measured(joint_state(3, SENSORS, position=loaded))
        c.on_tare(F.new('std_msgs/msg/Empty'))
    out.take()
    # The tip is loaded, and the rod forces say so: no tare on this one.
    assert core.on_measured(joint_state(4, SENSORS, position=loaded))
    level, message, _ = out.status(out.take())
    assert level == msgs.WARN and message.startswith('estimate implausible') and message.endswith(
        '; the tare is not taken: the next measurement tries it')
    assert core.tare_requested and np.all(core.offsets == 0.0)
    # Unloaded, it is taken, as by a core that never had the loaded measurement.
    for c in (core, fresh):
        assert c.on_rod_forces(joint_state(5, RODS, effort=unloaded_forces))
        assert c.on_measured(joint_state(6, SENSORS, position=unloaded + 1e-4))
        assert not c.tare_requested
        assert c.on_measured(joint_state(7, SENSORS, position=loaded))
    assert any(s.message.startswith('tared') for t, m in out.take() if t == '/diagnostics'
               for s in m.status)
    assert np.array_equal(core.offsets, fresh.offsets) and np.any(core.offsets != 0.0)
    assert np.array_equal(core.last_good.wrench, fresh.last_good.wrench)


def test_no_command_no_estimate(core):
    core, out = core
    lengths, _ = measurement(core, LOAD)
    assert not core.on_measured(joint_state(1, SENSORS, position=lengths))
    level, message, _ = out.status(out.take())
    assert level == msgs.WARN and 'no rod_lengths command yet' in message


def test_parameters_rebuild_and_are_checked(core):
    core, out = core
    lengths, _ = measurement(core, LOAD)
    ok, reason = core.set_parameters({'estimate': 'torque'})
    assert not ok and "estimate: 'torque'; accepted: force, wrench" in reason
    ok, reason = core.set_parameters({'tip_frame': 'base_link'})
    assert not ok and 'tip_frame' in reason
    assert core.set_parameters({'estimate': 'wrench', 'estimate_frame': 'tip'}) == (True, '')
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    assert core.on_measured(joint_state(2, SENSORS, position=lengths))
    wrench = out.take()[0][1]
    assert wrench.header.frame_id == 'rdsr_tip'
    assert core.last_good.covariance[5, 5] > 0.0          # the moment is estimated too


def tared_core(tmp_path, **params):
    """Return a core with a copy of the bundled calibration, the unloaded and loaded data."""
    path = tmp_path / 'pss_calibration.yaml'
    path.write_text((CONFIG / 'pss_calibration.yaml').read_text())
    out = Recorder()
    core = EstimatorCore(F, out, dict(PARAMS, calibration=str(path), **params))
    offsets = np.random.default_rng(5).normal(scale=3e-4, size=18)
    unloaded, _ = measurement(core, None, offsets)
    loaded, _ = measurement(core, LOAD, offsets)
    core.on_rod_lengths(joint_state(1, RODS, position=S))
    core.on_tare(F.new('std_msgs/msg/Empty'))
    core.on_measured(joint_state(3, SENSORS, position=unloaded))
    return core, out, path, offsets, loaded


def test_a_tare_is_recorded_in_the_calibration_file_and_read_back(tmp_path):
    core, out, path, offsets, loaded = tared_core(tmp_path)
    assert path.read_text().startswith('# Piecewise soft sensor (PSS) calibration')
    calibration = load_calibration(path)
    assert np.array_equal(calibration.gain, load_calibration(CONFIG / 'pss_calibration.yaml').gain)
    recorded = np.array([calibration.tare[name] for name in SENSORS])
    assert np.array_equal(recorded, core.offsets)
    assert np.allclose(recorded, offsets, atol=1e-9)
    # A node started later from the file answers as the tared one does.
    later = EstimatorCore(F, Recorder(), dict(PARAMS, calibration=str(path)))
    later.on_rod_lengths(joint_state(1, RODS, position=S))
    for each in (core, later):
        assert each.on_measured(joint_state(4, SENSORS, position=loaded))
    # Warm from the tare's estimate and cold: within the fit's tolerance (1e-2 std).
    spread = np.sqrt(np.diag(core.last_good.covariance))
    assert np.all(np.abs(later.last_good.wrench - core.last_good.wrench) <= 1e-2 * spread)
    assert np.allclose(later.last_good.wrench, LOAD, atol=1e-3)


def test_a_tare_is_not_recorded_when_not_wanted_or_not_writable(tmp_path):
    core, out, path, _, _ = tared_core(tmp_path, record_tare=False)
    assert 'tare' not in path.read_text() and np.any(core.offsets != 0.0)
    core.set_parameters({'record_tare': True})
    path.unlink()                                  # the file went away since the start
    core.on_tare(F.new('std_msgs/msg/Empty'))
    lengths, _ = measurement(core, None, core.offsets)
    core.on_measured(joint_state(5, SENSORS, position=lengths))
    assert core.last_error.startswith(f'tare not recorded in {path}: ')
    assert 'cannot read' in core.last_error and not path.exists()
    assert np.allclose(core.last_good.wrench, 0.0, atol=1e-6)     # tared all the same


def test_a_bad_recorded_tare_is_rejected_naming_it(tmp_path, core):
    path = tmp_path / 'cal.yaml'
    path.write_text((CONFIG / 'pss_calibration.yaml').read_text()
                    + '  tare:\n    offsets: {S1: 0.2}\n')
    with pytest.raises(ConfigError, match=r'tare.offsets.S1: 0.2 .*\[-0.05, 0.05\]'):
        EstimatorCore(F, Recorder(), dict(PARAMS, calibration=str(path)))
    path.write_text((CONFIG / 'pss_calibration.yaml').read_text()
                    + '  tare:\n    offsets: {S19: 0.001}\n')
    core, _ = core
    ok, reason = core.set_parameters({'calibration': str(path)})
    assert not ok and 'tare offset of S19, not a sensor of the robot (S1..S18)' in reason


def test_the_calibration_s_length_noise_weighs_each_sensor(tmp_path, core):
    """Recorded noise twice sensor_noise doubles every spread; below it, sensor_noise holds."""
    core, _ = core
    lengths, _ = measurement(core, LOAD)
    spreads = []
    for noise in (None, 2e-4, 1e-5):
        path = tmp_path / f'cal_{noise}.yaml'
        text = (CONFIG / 'pss_calibration.yaml').read_text()
        if noise is not None:
            text = text.replace('  sensors: {}', '  sensors: {' + ', '.join(
                f'{name}: {{length_noise: {noise}}}' for name in SENSORS) + '}')
        path.write_text(text)
        each = EstimatorCore(F, Recorder(), dict(PARAMS, calibration=str(path), modulus_std=0.0))
        each.on_rod_lengths(joint_state(1, RODS, position=S))
        assert each.on_measured(joint_state(2, SENSORS, position=lengths))
        spreads.append(np.sqrt(np.diag(each.last_good.covariance))[:3])
    assert np.allclose(spreads[1], 2.0 * spreads[0], rtol=0.02)     # prior aside
    assert np.array_equal(spreads[2], spreads[0])                    # sensor_noise, 1e-4


def test_a_new_core_has_loaded_every_kernel_an_estimate_needs(core):
    """The first estimate pays no kernel loads, which took more than its 50 ms budget."""
    pytest.importorskip('numba', reason='numba not installed: nothing compiled to load')
    core, _ = core
    lengths, forces = measurement(core, LOAD)
    build = ('from rdsr_model.cores.estimator_core import EstimatorCore\n'
             "core = EstimatorCore(F, lambda topic, msg: None, {'gravity_enabled': True})")
    drive = (f'core.on_rod_lengths(msgs.joint_state(F, 1, {RODS}, '
             f'position=np.array({S.tolist()})))\n'
             f'core.on_rod_forces(msgs.joint_state(F, 2, {RODS}, '
             f'effort=np.array({forces.tolist()})))\n'
             f'core.on_measured(msgs.joint_state(F, 3, {SENSORS}, '
             f'position=np.array({lengths.tolist()})))\n'
             'assert core.estimated == 1, core.failed')
    assert kernels_loaded_by(build, drive) == []


def test_a_sensed_equilibrium_past_a_limit_is_a_warning():
    """The estimate's equilibrium is checked as the model node's are: here its rod forces."""
    lengths, forces = measurement(EstimatorCore(F, Recorder(), PARAMS), LOAD)
    assert np.max(np.abs(forces)) > 1.0
    for limit, expected in ((1.0, msgs.WARN), (30.0, msgs.OK)):
        out = Recorder()
        core = EstimatorCore(F, out, {**PARAMS, 'max_rod_force': limit})
        core.on_rod_lengths(joint_state(1, RODS, position=S))
        assert core.on_measured(joint_state(2, SENSORS, position=lengths))
        level, message, _ = out.status()
        assert level == expected and message.startswith('estimated'), message
        assert ('beyond max_rod_force 1 N' in message) == (limit == 1.0)
