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

"""Every third-party module the package imports is declared in package.xml and setup.py."""

import ast
import configparser
import re
import sys
from xml.etree import ElementTree

import pytest
import yaml

from support import CONFIG

ROOT = CONFIG.parent
# Imported module -> (rosdep key, pip requirement); None where that route has no package.
PROVIDERS = {
    'numpy': ('python3-numpy', 'numpy'),
    'scipy': ('python3-scipy', 'scipy'),
    'yaml': ('python3-yaml', 'pyyaml'),
    'matplotlib': ('python3-matplotlib', 'matplotlib'),
    'numba': ('python3-numba', 'numba'),
    'rosbags': ('python3-rosbags-pip', 'rosbags'),
    'dask': ('python3-dask-pip', 'dask'),                   # the batch extra, pip-only
    'distributed': ('python3-dask-pip', 'distributed'),
    'rclpy': ('rclpy', 'ros-jazzy-rclpy'),
    'rcl_interfaces': ('rcl_interfaces', 'ros-rcl-interfaces'),
    'builtin_interfaces': ('builtin_interfaces', 'ros-builtin-interfaces'),
    'std_msgs': ('std_msgs', 'ros-jazzy-std-msgs'),
    'geometry_msgs': ('geometry_msgs', 'ros-jazzy-geometry-msgs'),
    'sensor_msgs': ('sensor_msgs', 'ros-jazzy-sensor-msgs'),
    'diagnostic_msgs': ('diagnostic_msgs', 'ros-jazzy-diagnostic-msgs'),
    'visualization_msgs': ('visualization_msgs', 'ros-jazzy-visualization-msgs'),
    'nav_msgs': ('nav_msgs', 'ros-jazzy-nav-msgs'),
    'tf2_msgs': ('tf2_msgs', None),          # /tf where installed; no wheel on PyPI
    'ament_index_python': ('ament_index_python', None),    # with ROS; no launch wheels here
    'launch': ('launch', None),
    'launch_ros': ('launch_ros', None),
    'pytest': ('python3-pytest', 'pytest'),
    'xdist': ('python3-pytest-xdist', 'pytest-xdist'),        # setup.cfg's addopts: -n
    'ament_copyright': ('ament_copyright', None),            # Debian's python3-ament-*
    'ament_flake8': ('ament_flake8', None),
    'ament_pep257': ('ament_pep257', None),
}
TEST_ONLY = {'pytest', 'xdist', 'ament_copyright', 'ament_flake8', 'ament_pep257'}


def imported_modules(folder: str) -> set[str]:
    """Top-level third-party modules imported anywhere under ``folder`` (all code paths)."""
    found = set()
    for path in (ROOT / folder).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split('.')[0])
            elif (isinstance(node, ast.Call) and getattr(node.func, 'attr', '') == 'importorskip'
                  and node.args and isinstance(node.args[0], ast.Constant)):
                found.add(node.args[0].value.split('.')[0])
    local = {'rdsr_model'} | {p.stem for p in (ROOT / 'test').glob('*.py')}
    if folder == 'test':
        found |= configured_plugins()
    return {m for m in found if m not in sys.stdlib_module_names and m not in local}


def configured_plugins() -> set[str]:
    """Pytest plugins that setup.cfg's options need: xdist for ``-n``."""
    config = configparser.ConfigParser()
    config.read(ROOT / 'setup.cfg')
    options = config['tool:pytest'].get('addopts', '').split()
    return {'xdist'} if '-n' in options else set()


def message_packages(folder: str, used: bool = True) -> set[str]:
    """
    Message packages named by type ('sensor_msgs/msg/JointState'), imported by name at run time.

    The tests name made-up types too (``used`` False: none are counted there).
    """
    found = set()
    if not used:
        return found
    for path in (ROOT / folder).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                match = re.fullmatch(r'([a-z][a-z0-9_]*)/msg/[A-Za-z0-9]+', node.value)
                if match:
                    found.add(match.group(1))
    return found


def declared_rosdep() -> tuple[set[str], set[str]]:
    """Return the runtime and the test keys of package.xml."""
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    runtime = {e.text for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    return runtime, {e.text for e in root.iter('test_depend')}


def declared_pip() -> set[str]:
    """Return the requirement names in setup.py's install_requires and extras_require."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'setup')
    keywords = {k.arg: ast.literal_eval(k.value) for k in call.keywords
                if k.arg in ('install_requires', 'extras_require')}
    requirements = keywords['install_requires'] + [
        r for extra in keywords['extras_require'].values() for r in extra]
    return {r.split('[')[0].split('>')[0].split('=')[0].split('<')[0].strip()
            for r in requirements}


@pytest.mark.parametrize('folder', ['rdsr_model', 'launch', 'test'])
def test_every_imported_module_is_declared(folder):
    runtime, test_keys = declared_rosdep()
    pip = declared_pip()
    modules = imported_modules(folder) | message_packages(folder, folder != 'test')
    if folder == 'rdsr_model':
        assert not modules & TEST_ONLY, f'the package imports test tools: {modules & TEST_ONLY}'
    for module in sorted(modules):
        assert module in PROVIDERS, (
            f'{folder} imports {module}: declare it in package.xml and setup.py, then add it '
            'to PROVIDERS here')
        key, requirement = PROVIDERS[module]
        kind = 'test' if module in TEST_ONLY else 'exec'
        keys = test_keys if module in TEST_ONLY else runtime
        assert key in keys, f'{module}: package.xml lacks <{kind}_depend>{key}'
        assert requirement is None or requirement in pip, (
            f'{module}: setup.py lacks {requirement}')


def test_every_declared_key_is_used_and_pip_keys_have_a_rosdep_rule():
    runtime, test_keys = declared_rosdep()
    used = {PROVIDERS[m][0] for folder in ('rdsr_model', 'launch', 'test')
            for m in imported_modules(folder) | message_packages(folder, folder != 'test')}
    assert (runtime | test_keys) - used == set(), 'declared but never imported'
    rules = yaml.safe_load((ROOT / 'rosdep' / 'rdsr_model.yaml').read_text())
    for key in runtime | test_keys:
        if key.endswith('-pip'):
            assert rules[key]['ubuntu']['pip']['packages'], key
