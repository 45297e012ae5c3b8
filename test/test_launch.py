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

"""
The launch file, as far as it can be tested without ROS launch (no wheels of it exist here).

It is loaded with stand-ins for launch, launch_ros and ament_index_python that record what it
asks for; every node must name an installed executable and a parameter file that has a
``/**/<node>: ros__parameters:`` section for it (any namespace).
"""

import ast
import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

from rdsr_model.cores.parameters import NODE_PARAMETERS
from support import CONFIG

ROOT = CONFIG.parent


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def load_launch(monkeypatch, file='rdsr_model.launch.py'):
    share = types.ModuleType('ament_index_python.packages')
    share.get_package_share_directory = lambda package: str(ROOT)
    launch = types.ModuleType('launch')
    launch.LaunchDescription = _Recorded
    actions = types.ModuleType('launch_ros.actions')
    actions.Node = _Recorded
    for name, module in {'ament_index_python': types.ModuleType('ament_index_python'),
                         'ament_index_python.packages': share, 'launch': launch,
                         'launch_ros': types.ModuleType('launch_ros'),
                         'launch_ros.actions': actions}.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('launch_file', ROOT / 'launch' / file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def console_scripts():
    tree = ast.parse((ROOT / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'setup')
    points = next(ast.literal_eval(k.value) for k in call.keywords if k.arg == 'entry_points')
    return {entry.split('=')[0].strip() for entry in points['console_scripts']}


@pytest.mark.parametrize('name, launched', [
    ('rdsr_model.launch.py', {'model_node', 'sensor_node', 'estimator_node', 'inverse_node'}),
    ('sim.launch.py', {'model_node', 'sensor_node', 'estimator_node', 'sim_node',
                       'controller_node'})])
def test_every_launched_node_exists_with_its_parameters(monkeypatch, name, launched):
    description = load_launch(monkeypatch, name)
    nodes = [node.kwargs for node in description.args[0]]
    assert {n['name'] for n in nodes} == launched
    scripts = console_scripts()
    for node in nodes:
        assert node['package'] == 'rdsr_model' and node['executable'] in scripts
        for path in node['parameters']:
            if isinstance(path, dict):      # overrides: parameters of that node
                assert set(path) <= {spec.name for spec in NODE_PARAMETERS[node['name']]}
                continue
            sections = yaml.safe_load(Path(path).read_text())
            assert 'ros__parameters' in sections[f"/**/{node['name']}"], path


RVIZ_DISPLAYS = {'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray',
                 'rviz_default_plugins/PoseArray': 'geometry_msgs/msg/PoseArray',
                 'rviz_default_plugins/Pose': 'geometry_msgs/msg/PoseStamped',
                 'rviz_default_plugins/PoseWithCovariance':
                     'geometry_msgs/msg/PoseWithCovarianceStamped'}


def test_the_rviz_displays_show_table_topics_of_their_types():
    """Each display's topic is a node output of the type the display takes; views distinct."""
    from rdsr_model.cores.topics import by_name

    config = yaml.safe_load((ROOT / 'rviz' / 'rdsr_model.rviz').read_text())
    shown = {}
    for display in config['Visualization Manager']['Displays']:
        if 'Topic' in display:
            topic = by_name(display['Topic']['Value'])
            assert topic is not None and topic.msgtype == RVIZ_DISPLAYS[display['Class']]
            shown[topic.name] = display
    assert {'backbone', 'backbone/estimated', 'tip_pose/estimated'} <= set(shown)
    assert 'rviz_default_plugins/TF' in {d['Class'] for d in
                                         config['Visualization Manager']['Displays']}
    assert shown['backbone']['Color'] != shown['backbone/estimated']['Color']
