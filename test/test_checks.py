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

"""Stability and physical validity of equilibria, against closed forms."""

import numpy as np
import pytest
from scipy.optimize import brentq

from rdsr_model.gvs.checks import ValidityCheck, rod_buckling_loads, stability
from rdsr_model.gvs.configurations import arc_strain
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from support import CONFIG

NO_RODS = np.zeros(0)


@pytest.fixture(scope='module')
def column():
    """Make the Table I rig, rods free, without gravity: a cantilever column."""
    path = CONFIG / 'rdsr_one_module.yaml'
    return RobotModel(load_description(path, ['scene.gravity=[0, 0, 0]']))


def compressed(model, force):
    problem = StaticsProblem(model, Scene(tip_wrench=[-force, 0, 0, 0, 0, 0]))
    result = StaticsSolver(problem).solve(NO_RODS).require()
    return stability(problem, result.x, NO_RODS)


def test_a_compressed_column_turns_unstable_at_its_buckling_load(column):
    """Euler's cantilever load, for an extensible rod: P = P_E / (1 - P_E / EA)."""
    sigma = column.screw_stiffness(0)
    euler = np.pi**2 * sigma[2, 2] / (4 * 0.160**2)
    expected = euler / (1 - euler / sigma[3, 3])
    critical = brentq(lambda f: compressed(column, f).min_eigenvalue, 0.5 * euler, 2 * euler,
                      xtol=1e-8)
    assert critical == pytest.approx(expected, rel=2e-3)
    assert compressed(column, 0.9 * expected).stable
    below, above = compressed(column, 0.99 * expected), compressed(column, 1.01 * expected)
    assert below.stable and below.min_eigenvalue > 0
    assert not above.stable and above.min_eigenvalue < 0


def test_the_unloaded_robot_is_as_stiff_as_at_rest(two_module):
    problem = StaticsProblem(two_module, Scene())
    lengths = problem.rest_lengths
    result = StaticsSolver(problem).solve(lengths).require()
    check = stability(problem, result.x, lengths)
    assert check.stable and check.min_eigenvalue == pytest.approx(1.0)


def test_a_credible_equilibrium_has_no_warnings(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    result = StaticsSolver(problem).solve([0.158, 0.160, 0.161, 0.329, 0.330, 0.331]).require()
    assert ValidityCheck(two_module).warnings(result.q, result.rod_forces) == []


def test_a_tight_coil_and_large_rod_forces_are_flagged(two_module):
    problem = StaticsProblem(two_module, Scene())
    result = StaticsSolver(problem).solve([0.160, 0.160, 0.080, 0.330, 0.330, 0.330]).require()
    warnings = ValidityCheck(two_module).warnings(result.q, result.rod_forces)
    assert any('module_1: surface strain' in w for w in warnings)
    assert any(w.startswith('rod_3: force') and 'max_rod_force' in w for w in warnings)


def test_an_inverted_section_is_flagged(two_module):
    # Curvature 1 / 15 mm on a body of 21 mm outer radius: the inner surface folds back.
    q = arc_strain(two_module, 0, 0.160, 0.160 / 0.015, 0.3)
    warnings = ValidityCheck(two_module).warnings(q, np.zeros(6))
    assert any(w.startswith('module_1: the section inverts') for w in warnings)
    mild = arc_strain(two_module, 0, 0.160, 0.160 / 0.030, 0.3)
    assert not any('inverts' in w for w in ValidityCheck(two_module).warnings(mild, np.zeros(6)))


def test_rod_buckling_in_the_channel(two_module):
    # Table II: NiTi rods, E 10 GPa, r 0.65 mm, in silicone of E 110 kPa: 2 sqrt(k E I).
    expected = 24.8369
    assert np.allclose(rod_buckling_loads(two_module), expected, atol=1e-4)
    pushed = np.array([0, 0, -1.01 * expected, 0, 0, 0])
    warnings = ValidityCheck(two_module).warnings(np.zeros(two_module.dof), pushed)
    assert [w for w in warnings if 'buckling' in w] == [
        f'rod_3: pushed with {1.01 * expected:.2f} N, beyond its buckling load in the channel '
        f'({expected:.2f} N)']


def test_the_solvers_last_jacobian_gives_the_same_verdict(two_module, column):
    """The node tests stability with the solver's last J: close to the exact one, same sign."""
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0],
                                               tip_wrench=[1.96, 0, 0, 0, 0, 0]))
    lengths = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    result = StaticsSolver(problem).solve(lengths).require()
    exact = stability(problem, result.x, lengths)
    reused = stability(problem, result.x, lengths, result.jacobian)
    assert reused.stable == exact.stable
    assert reused.min_eigenvalue == pytest.approx(exact.min_eigenvalue, rel=1e-3)
    for force in (1.0, 3.0):                  # either side of the column's buckling load
        column_problem = StaticsProblem(column, Scene(tip_wrench=[-force, 0, 0, 0, 0, 0]))
        solved = StaticsSolver(column_problem).solve(NO_RODS).require()
        assert (stability(column_problem, solved.x, NO_RODS, solved.jacobian).stable
                == stability(column_problem, solved.x, NO_RODS).stable)
