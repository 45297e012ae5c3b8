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

"""The flat public API: every advertised name resolves, and importing it is cheap."""

import importlib
import subprocess
import sys

import pytest

import rdsr_model
from support import CONFIG


@pytest.mark.parametrize('name', rdsr_model.__all__)
def test_every_public_name_resolves_to_its_layer(name):
    value = getattr(rdsr_model, name)
    layer = importlib.import_module(f'rdsr_model.{rdsr_model._API[name]}')
    # a layer's module, or the package's resources (the bundled files)
    assert getattr(layer, name) is value and (layer.__name__.count('.') == 2
                                              or layer.__name__ == 'rdsr_model.resources')
    if callable(value):         # classes and functions; the constants are documented in place
        assert value.__module__ == layer.__name__ and value.__doc__


def test_unknown_names_are_attribute_errors():
    with pytest.raises(AttributeError, match='no attribute'):
        rdsr_model.no_such_name


def test_importing_the_package_loads_no_layer():
    code = ('import sys, rdsr_model; '
            'print(sorted(m for m in sys.modules if m.startswith("rdsr_model.")))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == '[]', out.stdout + out.stderr


def test_the_docstring_example_runs():
    model = rdsr_model.RobotModel(rdsr_model.load_description(CONFIG / 'rdsr_two_module.yaml'))
    problem = rdsr_model.StaticsProblem(model, rdsr_model.Scene(gravity=[9.81, 0, 0]))
    result = rdsr_model.StaticsSolver(problem).solve([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    assert result.require().converged
