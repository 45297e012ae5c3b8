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
The layers: each imports only those below it, and only nodes/ imports ROS.

maths -> gvs -> inverse -> cores -> offline -> nodes, and offline -> batch -> cli; resources.py
is a leaf any layer but maths, gvs and inverse may use. The layer graph has no cycle. The core and
the offline tools import with every ROS package blocked.
"""

import ast
import subprocess
import sys

import pytest

from support import CONFIG

PACKAGE = CONFIG.parent / 'rdsr_model'
ALLOWED = {
    'maths': set(),
    'gvs': {'maths'},
    'inverse': {'maths', 'gvs'},
    'cores': {'maths', 'gvs', 'inverse', 'resources'},
    'offline': {'maths', 'gvs', 'inverse', 'cores', 'resources'},
    'nodes': {'maths', 'gvs', 'inverse', 'cores', 'resources'},
    'resources': set(),
    'cli': {'maths', 'gvs', 'inverse', 'cores', 'offline', 'resources', 'batch'},
    'batch': {'maths', 'gvs', 'inverse', 'cores', 'offline', 'resources'},  # commands: injected
    '__main__': {'cli', 'resources'},
    '__init__': set(),          # its public names are loaded lazily, by name
}
# resources.py asks ament_index_python for the installed share folder when it is there, and falls
# back to the source tree: an optional import, so it is not in this list.
ROS = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'geometry_msgs',
       'sensor_msgs', 'diagnostic_msgs', 'visualization_msgs', 'launch', 'launch_ros'}


def modules():
    """Every module of the package as (dotted name, layer, path)."""
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
        yield '.'.join(parts), parts[1], path


def imports(name, path):
    """Absolute names of everything a module imports, anywhere in it."""
    package = name.split('.')[:-1] if path.name != '__init__.py' else name.split('.')
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = '.'.join(base + ([node.module] if node.module else []))
            yield module
            if not node.module:
                yield from (f'{module}.{alias.name}' for alias in node.names)


def layer_of(module):
    parts = module.split('.')
    return parts[1] if parts[0] == 'rdsr_model' and len(parts) > 1 else None


@pytest.mark.parametrize('name, layer, path', list(modules()), ids=lambda v: str(v))
def test_each_layer_imports_only_those_below_it(name, layer, path):
    for target in imports(name, path):
        target_layer = layer_of(target)
        if target_layer is not None and target_layer != layer:
            assert target_layer in ALLOWED[layer], f'{name} ({layer}) imports {target}'
        if layer != 'nodes':
            assert target.split('.')[0] not in ROS, f'{name} imports {target}; only nodes/ may'


def test_every_layer_is_known():
    assert {layer for _, layer, _ in modules()} == set(ALLOWED)


def layer_graph():
    """Return the layers' import graph: what ALLOWED permits and every import between layers."""
    graph = {layer: set(targets) for layer, targets in ALLOWED.items()}
    for name, layer, path in modules():
        for target in imports(name, path):
            target_layer = layer_of(target)
            if target_layer is not None and target_layer != layer:
                graph[layer].add(target_layer)
    return graph


def find_cycle(graph):
    """Return a cycle of a directed graph as [a, b, ..., a], or None if it has none."""
    done, path = set(), []

    def visit(node):
        if node in path:
            return path[path.index(node):] + [node]
        if node in done:
            return None
        path.append(node)
        for target in sorted(graph.get(node, ())):
            found = visit(target)
            if found:
                return found
        path.pop()
        done.add(node)
        return None

    return next((found for node in sorted(graph) if (found := visit(node))), None)


def test_the_cycle_check_finds_cycles():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b'}, 'b': {'b'}}) == ['b', 'b']
    assert find_cycle({'a': {'b', 'c'}, 'b': {'c'}, 'c': set()}) is None


def test_the_layer_graph_has_no_cycle():
    cycle = find_cycle(layer_graph())
    assert cycle is None, 'the layers import in a circle: ' + ' -> '.join(cycle)


def test_core_imports_without_ros():
    names = [name for name, layer, _ in modules() if layer != 'nodes' and layer != '__main__']
    code = '; '.join(
        ['import sys'] + [f'sys.modules[{name!r}] = None' for name in sorted(ROS)]
        + [f'import {name}' for name in names] + ['print("ok")'])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr


ENGINE = {'dask', 'distributed'}


@pytest.mark.parametrize('name, layer, path', list(modules()), ids=lambda v: str(v))
def test_only_the_batch_layer_imports_the_engine(name, layer, path):
    for target in imports(name, path):
        if layer != 'batch':
            assert target.split('.')[0] not in ENGINE, f'{name} imports {target}; only batch/'


def test_everything_imports_without_the_engine():
    names = [name for name, layer, _ in modules() if layer != 'nodes' and layer != '__main__']
    code = '; '.join(
        ['import sys'] + [f'sys.modules[{name!r}] = None' for name in sorted(ENGINE | ROS)]
        + [f'import {name}' for name in names] + ['print("ok")'])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr
