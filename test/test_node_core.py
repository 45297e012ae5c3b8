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

"""The frame the four node cores share: parameters, status, all-or-nothing changes."""

import pytest
from rosbags.typesys import Stores, get_typestore
from support import CONFIG, Recorder

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.diagnostics import STATUS_NAMES
from rdsr_model.cores.estimator_core import EstimatorCore
from rdsr_model.cores.inverse_core import InverseCore
from rdsr_model.cores.model_core import ModelCore
from rdsr_model.cores.node_core import NodeCore
from rdsr_model.cores.parameters import DIAGNOSTICS_PERIOD, ParameterSpec
from rdsr_model.cores.sensor_core import SensorCore
from rdsr_model.cores.controller_core import ControllerCore
from rdsr_model.cores.sim_core import SimCore
from rdsr_model.gvs.yaml_config import ConfigError

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))


class Rows(NodeCore):
    """A core whose ``size`` builds its rows; size 7 is a file that does not load, 8 unreadable."""

    SPECS = (ParameterSpec('size', 1, 'number of rows', 1, 10),
             ParameterSpec('base_frame', 'base', 'base frame'),
             ParameterSpec('tip_frame', 'tip', 'tip frame'),
             DIAGNOSTICS_PERIOD)
    NODE = 'model_node'

    def __init__(self, parameters=None):
        super().__init__(F, Recorder(), parameters)
        self.rows = [0] * self.params['size']
        self.last = 'kept'

    def _prepare(self, checked, params):
        if 'size' not in checked:
            return {}
        if params['size'] == 7:
            raise ConfigError('size: 7 rows do not load')
        if params['size'] == 8:
            raise OSError('size: 8 rows cannot be read')
        return {'rows': [0] * params['size'], 'last': None}


def state(core):
    return dict(core.params), core.status.period, core.rows, core.last


@pytest.mark.parametrize('changes, fragment', [
    ({'size': 7, 'diagnostics_period': 5.0}, 'rejected: size: 7 rows do not load'),
    ({'size': 8, 'diagnostics_period': 5.0}, 'rejected: size: 8 rows cannot be read'),
    ({'size': 3, 'diagnostics_period': -1.0}, 'rejected: diagnostics_period: -1.0'),
    ({'size': 3, 'no_such': 1}, 'rejected: no_such: unknown parameter'),
    ({'size': 3, 'tip_frame': 'base'}, "rejected: tip_frame: 'base' is also the base_frame"),
])
def test_a_rejected_change_leaves_the_core_as_it_was(changes, fragment):
    core = Rows({'size': 2})
    before = state(core)
    ok, reason = core.set_parameters(changes)
    assert not ok and reason.startswith(fragment), reason
    after = state(core)
    assert after == before and after[2] is before[2]    # the very rows, not new ones


def test_an_accepted_change_commits_everything_at_once():
    core = Rows()
    assert core.set_parameters({'size': 3, 'diagnostics_period': 2.0}) == (True, '')
    assert core.params == {'size': 3, 'base_frame': 'base', 'tip_frame': 'tip',
                           'diagnostics_period': 2.0}
    assert core.status.period == 2.0 and core.rows == [0, 0, 0] and core.last is None
    rows = core.rows
    assert core.set_parameters({'diagnostics_period': 0.5}) == (True, '')     # builds nothing
    assert core.status.period == 0.5 and core.rows is rows


def test_a_new_core_checks_its_parameters_and_reports_its_last_error():
    with pytest.raises(ValueError, match='size: 11'):
        Rows({'size': 11})
    with pytest.raises(ValueError, match='the two must differ'):
        Rows({'tip_frame': 'base'})
    core = Rows()
    assert core.params['diagnostics_period'] == DIAGNOSTICS_PERIOD.default
    core.status.report(1, msgs.WARN, 'size: too few rows', {})
    assert core.last_error == 'size: too few rows'
    assert [t for t, _ in core.publish.take()] == ['/diagnostics']


def test_the_cores_are_node_cores_of_their_nodes():
    cores = (ModelCore, SensorCore, EstimatorCore, InverseCore, SimCore, ControllerCore)
    assert all(issubclass(core, NodeCore) for core in cores)
    assert sorted(core.NODE for core in cores) == sorted(STATUS_NAMES)


def test_a_sensor_core_keeps_its_calibration_and_pairing_when_a_change_fails(tmp_path):
    core = SensorCore(F, Recorder())
    pending, calibration = core.pending, core.calibration
    ok, reason = core.set_parameters({'calibration': str(tmp_path / 'none.yaml'),
                                      'diagnostics_period': 5.0})
    assert not ok and 'calibration: ' in reason and 'cannot read' in reason, reason
    assert core.calibration is calibration and core.pending is pending
    assert core.status.period == core.params['diagnostics_period'] != 5.0
    more = tmp_path / 'more.yaml'
    more.write_text((CONFIG / 'pss_calibration.yaml').read_text().replace(
        'channels: [', 'channels: [S0, ', 1))
    assert core.set_parameters({'calibration': str(more)}) == (True, '')
    assert core.names[0] == 'S0' and core.pending is not pending    # other sensors: afresh


@pytest.mark.parametrize('core', [ModelCore, SensorCore, EstimatorCore, InverseCore, SimCore,
                                  ControllerCore],
                         ids=lambda core: core.NODE)
def test_the_bundled_parameters_file_lists_every_parameter_at_its_default(core):
    """A node started without --params-file behaves as with config/params.yaml."""
    import yaml
    data = yaml.safe_load((CONFIG / 'params.yaml').read_text())
    listed = data[f'/**/{core.NODE}']['ros__parameters']
    defaults = {spec.name: spec.default for spec in core.SPECS}
    assert listed == defaults
