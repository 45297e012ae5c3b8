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

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import brentq

from rdsr_model.gvs import checks
from rdsr_model.gvs.checks import ValidityCheck, rod_buckling_loads, stability
from rdsr_model.gvs.configurations import arc_strain
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.kinematics import REST_STRAIN, compiled_kernels
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from support import CONFIG

_STABILITY_OF = checks._stability_of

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


def reference_eigenvalue(jac, stiffness, n):
    """
    Return the scaled eigenvalue and symmetry as the checks first computed them.

    With scipy's null space and np.allclose.
    """
    scale = 1.0 / np.sqrt(np.abs(np.diag(stiffness)))
    tangent = scale[:, None] * jac[:n, :n] * scale[None, :]
    constraints = jac[n:, :n] * scale[None, :]
    basis = null_space(constraints) if constraints.size else np.eye(n)
    if basis.shape[1] == 0:
        return np.inf, True
    reduced = basis.T @ tangent @ basis
    if np.allclose(reduced, reduced.T, rtol=1e-9, atol=1e-12 * np.abs(reduced).max()):
        return float(np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0]), True
    return float(np.min(np.linalg.eigvals(reduced).real)), False


def random_jacobians():
    """
    Yield (jac, stiffness, n): 0 to n rods, some dependent.

    Symmetric, not, or nearly (at the symmetry test's tolerances).
    """
    rng = np.random.default_rng(7)
    for n, m, asymmetry, dependent in [(18, 6, 0, 0), (44, 6, 0, 0), (18, 6, 1, 0),
                                       (12, 0, 0, 0), (12, 3, 1, 0), (18, 6, 0, 2),
                                       (6, 6, 0, 0), (8, 3, 0, 1), (8, 0, 3e-11, 0),
                                       (8, 0, 3e-10, 0), (8, 0, 3e-9, 0)]:
        for _ in range(5):
            stiffness = np.diag(rng.uniform(0.1, 10.0, n)) + 0.01 * rng.normal(size=(n, n))
            h = rng.normal(size=(n, n)) + 4 * np.eye(n)
            h = h + h.T + asymmetry * rng.normal(size=(n, n)) if asymmetry < 1 else h
            b = rng.normal(size=(n, m))
            if dependent:
                b[:, -dependent:] = b[:, :dependent] * 3.0
            jac = np.block([[h, b], [b.T, np.zeros((m, m))]])
            yield jac, stiffness, n


def solved_jacobians(two_module, column):
    """Yield (jac, stiffness, n) at equilibria: loaded, compressed either side of buckling."""
    scenes = [(two_module, Scene(gravity=[9.81, 0, 0], tip_wrench=[1.96, 0, 0, 0, 0, 0]),
               np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])),
              (two_module, Scene(tip_wrench=[0, 0, 0, 0, 0.05, 0.02]),   # a dead moment
               np.array([0.158, 0.160, 0.161, 0.329, 0.330, 0.331]))]
    scenes += [(column, Scene(tip_wrench=[-f, 0, 0, 0, 0, 0]), NO_RODS) for f in (1.0, 3.0)]
    for model, scene, lengths in scenes:
        problem = StaticsProblem(model, scene)
        result = StaticsSolver(problem).solve(lengths).require()
        yield problem.evaluate(result.x, lengths)[1], problem.stiffness, problem.dof


def test_the_checks_eigenvalue_is_the_null_space_one(two_module, column):
    """Compiled or numpy: the eigenvalue of scipy's null space and allclose, to 1e-12."""
    kernel = checks._KERNELS[0] if checks.compiled_checks() else None
    asymmetric = 0
    for jac, stiffness, n in [*random_jacobians(), *solved_jacobians(two_module, column)]:
        expected, reference_symmetric = reference_eigenvalue(jac, stiffness, n)
        reduced, symmetric = checks.reduced_tangent(jac, stiffness, n)
        assert symmetric == reference_symmetric
        asymmetric += not symmetric
        assert checks.smallest_eigenvalue(reduced, symmetric) == pytest.approx(
            expected, rel=1e-12, abs=1e-12)
        if kernel is not None:
            compiled, same, _ = kernel(jac, stiffness, n, checks.STABLE_EIGENVALUE)
            assert same == symmetric and compiled.shape == reduced.shape
            assert checks.smallest_eigenvalue(compiled, same) == pytest.approx(
                expected, rel=1e-12, abs=1e-12)
    assert asymmetric >= 10        # the unsymmetric path ran (random and the dead moment)


THRESHOLDS = (checks.STABLE_EIGENVALUE, 0.1)    # stability itself; the stale-Jacobian margin
CLEAR = 1e-8        # |lambda_min - t| beyond this, relative to max |lambda|: a clear verdict


def modes():
    """Return the check modes to run: numpy, and compiled where numba is installed."""
    return [False, True] if checks._KERNELS is not None else [False]


def test_the_cholesky_verdict_is_the_eigenvalue_verdict(two_module, column):
    """
    lambda_min(M) > t iff M - t I has a Cholesky factor: the same verdicts as eigvalsh.

    On the random and the solved Jacobians, through the check, and on random symmetric M
    with lambda_min on either side of t, by the numpy and the compiled test; for t the
    stability threshold and the stale-Jacobian margin.
    """
    cases = [*random_jacobians(), *solved_jacobians(two_module, column)]
    rng = np.random.default_rng(3)
    matrices = []
    for k in (1, 6, 24, 38):
        for offset in (-0.5, -1e-3, -1e-6, 1e-6, 1e-3, 0.5):
            rotation = np.linalg.qr(rng.normal(size=(k, k)))[0]
            spread = np.r_[0.0, rng.uniform(0.0, 3.0, k - 1)]     # lambda_min 0, shifted below
            matrices.append(((rotation * spread) @ rotation.T, offset))
    kernel = pytest.importorskip('rdsr_model.gvs.checks_numba') if checks._KERNELS else None
    for threshold in THRESHOLDS:
        sides = set()
        for jac, stiffness, n in cases:
            expected, symmetric = reference_eigenvalue(jac, stiffness, n)
            reduced = checks.reduced_tangent(jac, stiffness, n)[0]
            size = np.abs(np.linalg.eigvals(reduced)).max() if reduced.size else 1.0
            if abs(expected - threshold) <= CLEAR * size:
                continue
            problem = SimpleNamespace(stiffness=stiffness, dof=n, rod_compliance=False)
            for compiled in modes():
                with compiled_kernels(compiled):
                    check = checks._stability_of(problem, jac, threshold)
                assert check.stable == (expected > threshold)
            if symmetric and np.isfinite(expected):
                sides.add(expected > threshold)
        assert sides == {False, True}       # robots and random Jacobians on either side
        sides = set()
        for spectrum, offset in matrices:
            reduced = spectrum + (threshold + offset) * np.eye(len(spectrum))
            least = np.linalg.eigvalsh(reduced)[0]
            assert abs(least - threshold) > CLEAR * np.abs(np.linalg.eigvalsh(reduced)).max()
            sides.add(least > threshold)
            assert checks.eigenvalues_exceed(reduced, threshold) == (least > threshold)
            if kernel is not None:
                assert kernel._symmetric_and_above(reduced, threshold) == (True,
                                                                           least > threshold)
        assert sides == {False, True}


def test_compiled_and_numpy_checks_agree(two_module, column):
    """The same verdicts, the eigenvalues (read lazily) to 1e-10 relative."""
    if checks._KERNELS is None:
        pytest.skip('numba not installed: no compiled check to compare')
    for jac, stiffness, n in [*random_jacobians(), *solved_jacobians(two_module, column)]:
        problem = SimpleNamespace(stiffness=stiffness, dof=n, rod_compliance=False)
        for threshold in THRESHOLDS:
            with compiled_kernels(True):
                compiled = checks._stability_of(problem, jac, threshold)
            with compiled_kernels(False):
                plain = checks._stability_of(problem, jac, threshold)
            assert compiled.stable == plain.stable
            assert compiled.min_eigenvalue == pytest.approx(plain.min_eigenvalue, rel=1e-10,
                                                            abs=1e-12)


def test_the_lazy_eigenvalue_is_the_eigvalsh_one(two_module, column, monkeypatch):
    """
    Computed when first read, once, and the eigenvalue of the first code to 1e-10.

    A symmetric M's verdict computes no eigenvalue; an unsymmetric one's needs it.
    """
    calls = []
    smallest = checks.smallest_eigenvalue
    monkeypatch.setattr(checks, 'smallest_eigenvalue',
                        lambda *args: calls.append(args) or smallest(*args))
    lazy = 0
    for jac, stiffness, n in [*random_jacobians(), *solved_jacobians(two_module, column)]:
        expected, symmetric = reference_eigenvalue(jac, stiffness, n)
        problem = SimpleNamespace(stiffness=stiffness, dof=n, rod_compliance=False)
        for compiled in modes():
            calls.clear()
            with compiled_kernels(compiled):
                check = checks._stability_of(problem, jac, checks.STABLE_EIGENVALUE)
            assert len(calls) == (not symmetric)
            assert check.min_eigenvalue == pytest.approx(expected, rel=1e-10, abs=1e-12)
            assert check.min_eigenvalue == check.min_eigenvalue and len(calls) == 1
            lazy += symmetric
    assert lazy >= 40


def test_a_stability_holds_a_given_eigenvalue_or_the_reduced_tangent():
    """Built as before (by position or keyword) or from M; equal by verdict and eigenvalue."""
    reduced = np.diag([3.0, 0.25, 1.0])
    assert checks.Stability(True, reduced=reduced) == checks.Stability(True, 0.25)
    assert checks.Stability(stable=True, min_eigenvalue=0.25) != checks.Stability(False, 0.25)
    assert checks.Stability(True, reduced=reduced) != checks.Stability(True, 0.5)
    assert checks.Stability(True, reduced=np.zeros((0, 0))).min_eigenvalue == np.inf
    assert repr(checks.Stability(False, -0.25)) == 'Stability(stable=False, min_eigenvalue=-0.25)'
    for wrong in ({}, {'min_eigenvalue': 0.25, 'reduced': reduced}):
        with pytest.raises(TypeError, match='one of the two'):
            checks.Stability(True, **wrong)


def test_the_reflectors_give_z_transpose_a_z():
    """
    (Q^T A Q)[m:, m:] from the reflectors is Z^T A Z, Z = Q[:, m:] an orthonormal null(C).

    Q = H_0 ... H_{m-1} formed here from (V, tau), against the compact form I - V^T T V; A
    unsymmetric; a row of C already along e_k leaves its reflector the identity (tau 0).
    """
    kernels = pytest.importorskip('rdsr_model.gvs.checks_numba')
    rng = np.random.default_rng(13)
    for n, m in [(44, 6), (18, 6), (8, 1), (12, 11), (9, 3)]:
        constraints = rng.normal(size=(m, n))
        if n == 9:
            constraints[0] = np.eye(n)[0] * 2.0     # its reflector: H_0 = I
        a = rng.normal(size=(n, n))
        v, tau, certain = kernels._householder_reflectors(constraints)
        assert certain and (tau[0] == 0.0) == (n == 9)
        q = np.eye(n)
        for k in range(m):
            q = q @ (np.eye(n) - tau[k] * np.outer(v[k], v[k]))
        np.testing.assert_allclose(np.eye(n) - v.T @ kernels._compact_wy(v, tau) @ v, q,
                                   atol=1e-14)
        z = q[:, m:]
        np.testing.assert_allclose(z.T @ z, np.eye(n - m), atol=1e-13)
        np.testing.assert_allclose(constraints @ z, 0.0, atol=1e-13)
        np.testing.assert_allclose(kernels._reflected_trailing_block(a, v, tau), z.T @ a @ z,
                                   rtol=1e-12, atol=1e-12)
    # A rank-deficient C has no certificate (the check then takes the SVD's basis).
    dependent = rng.normal(size=(3, 8))
    dependent[2] = dependent[0] * 3.0
    assert not kernels._householder_reflectors(dependent)[2]


def test_a_stability_check_with_or_without_numba_is_the_same(two_module, monkeypatch):
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    lengths = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    result = StaticsSolver(problem).solve(lengths).require()
    compiled = stability(problem, result.x, lengths)
    monkeypatch.setattr(checks, '_KERNELS', None)
    plain = stability(problem, result.x, lengths)
    assert plain.stable == compiled.stable
    assert plain.min_eigenvalue == pytest.approx(compiled.min_eigenvalue, rel=1e-12)


def test_a_stale_jacobian_near_buckling_is_checked_again(column):
    """Just past the column's buckling load, J from 5 mm of tip travel away reads stable."""
    critical = brentq(lambda f: compressed(column, f).min_eigenvalue, 1.0, 3.0, xtol=1e-10)
    sampler = ShapeSampler(column, 2)
    for ratio in (0.999, 1.0002, 1.001):
        problem = StaticsProblem(column, Scene(tip_wrench=[-ratio * critical, 0, 0, 0, 0, 0]))
        x = StaticsSolver(problem).solve(NO_RODS).require().x
        exact = stability(problem, x, NO_RODS)
        assert abs(exact.min_eigenvalue) < 0.01
        # Bend it sideways: the coordinate that moves the tip most along y, by 5 mm of tip.
        moves = np.array([sampler.poses(x + 1e-6 * e)[1][1, 3] for e in np.eye(problem.dof)])
        k = int(np.argmax(np.abs(moves)))
        away = x.copy()
        away[k] += 5e-3 / (moves[k] / 1e-6)
        stale = problem.evaluate(away, NO_RODS)[1]
        if ratio == 1.0002:       # what the stale Jacobian alone would say: the wrong verdict
            assert stability(problem, x, NO_RODS, stale).stable and not exact.stable
        assert stability(problem, x, NO_RODS, stale, margin=0.1) == exact


def test_a_clear_verdict_from_a_stale_jacobian_evaluates_nothing(two_module, monkeypatch):
    """Far from critical, the solver's Jacobian 3 mm of rod travel away decides alone."""
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    lengths = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    solver = StaticsSolver(problem)
    result = solver.solve(lengths).require()
    moved = solver.solve(lengths + np.r_[3e-3, 0, 0, 0, 0, 0]).require()
    exact = stability(problem, result.x, lengths)
    evaluated = []
    monkeypatch.setattr(problem, 'evaluate', lambda *a: evaluated.append(a) or
                        StaticsProblem.evaluate(problem, *a))
    reused = stability(problem, result.x, lengths, moved.jacobian, margin=0.1)
    assert evaluated == [] and reused.stable
    assert reused.min_eigenvalue == pytest.approx(exact.min_eigenvalue, rel=0.05)
    assert stability(problem, result.x, lengths, moved.jacobian,
                     margin=exact.min_eigenvalue + 0.5) == exact
    assert len(evaluated) == 1


def old_warnings(check, q, rod_forces):
    """Return the validity warnings as first written (one link at a time, numpy)."""
    out = []
    xi = (check.phi @ q).reshape(-1, 6) + REST_STRAIN
    for (link, x), start, stop in zip(check.links, check.starts[:-1], check.starts[1:]):
        w, v = xi[start:stop, :3], xi[start:stop, 3:]
        radius = link.body.outer_radius
        dy, dz = radius * check.cos, radius * check.sin
        axial = v[:, 0:1] + w[:, 1:2] * dz - w[:, 2:3] * dy
        lateral_y = v[:, 1:2] - w[:, 0:1] * dz
        lateral_z = v[:, 2:3] + w[:, 0:1] * dy
        least = axial.min(axis=1)
        if np.any(least <= 0.0):
            at = x[int(np.argmin(least))]
            out.append(f'{link.name}: the section inverts at {1e3 * at:.1f} mm (an outer '
                       'fibre turns past the section plane)')
        stretch = np.sqrt(axial**2 + lateral_y**2 + lateral_z**2)
        strain = np.abs(stretch - 1.0).max()
        if strain > check.limits.max_material_strain:
            out.append(f'{link.name}: surface strain {strain:.2f} beyond the linear material '
                       f'law (max_material_strain {check.limits.max_material_strain:g})')
    for rod, force, critical in zip(check.model.rods, rod_forces, check.buckling):
        if -force > critical:
            out.append(f'{rod.name}: pushed with {-force:.2f} N, beyond its buckling load '
                       f'in the channel ({critical:.2f} N)')
        if abs(force) > check.limits.max_rod_force:
            out.append(f'{rod.name}: force {force:.2f} N beyond max_rod_force '
                       f'{check.limits.max_rod_force:g} N')
    return out


def test_the_validity_warnings_are_those_of_the_first_code(two_module, monkeypatch):
    rng = np.random.default_rng(11)
    check = ValidityCheck(two_module)
    seen = set()
    cases = [(rng.normal(size=two_module.dof) * scale, rng.normal(size=6) * 20.0)
             for scale in (0.5, 2.0, 8.0) for _ in range(30)]
    cases.append((arc_strain(two_module, 0, 0.160, 0.160 / 0.015, 0.3), np.zeros(6)))
    for q, forces in cases:
        expected = old_warnings(check, q, forces)
        assert check.warnings(q, forces) == expected
        seen |= {w.split(':')[1].split()[0] for w in expected}
    assert {'the', 'surface', 'pushed', 'force'} <= seen    # every kind of warning came up
    monkeypatch.setattr(checks, '_KERNELS', None)
    plain = ValidityCheck(two_module)
    assert all(plain.warnings(q, forces) == check.warnings(q, forces) for q, forces in cases)


def test_compiled_surface_extremes_are_numpys():
    """Equal arrays, NaN where numpy's are: a NaN strain and an inversion after a NaN."""
    kernel = pytest.importorskip('rdsr_model.gvs.checks_numba').surface_extremes_kernel
    rng = np.random.default_rng(5)
    angles = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    cos, sin = np.cos(angles), np.sin(angles)
    starts, radius = np.array([0, 17, 34, 40]), np.array([0.021, 0.018, 0.03])
    for scale in (0.1, 10.0, 40.0):
        xi = rng.normal(size=(40, 6)) * scale + REST_STRAIN
        cases = [xi]
        for row in (3, 20):
            with_nan = xi.copy()
            with_nan[row, 1] = np.nan
            cases.append(with_nan)
        if scale == 0.1:        # a NaN, then the only inversion of the link
            folded = REST_STRAIN + np.zeros((40, 6))
            folded[0, 1], folded[5, 3] = np.nan, -0.5
            cases.append(folded)
            assert checks.surface_extremes(folded, starts, radius, cos, sin)[0][0]
        for case in cases:
            expected = checks.surface_extremes(case, starts, radius, cos, sin)
            got = kernel(case, starts, radius, cos, sin)
            for a, b in zip(got, expected):
                np.testing.assert_array_equal(a, b)


def test_the_one_switch_turns_the_check_kernels_off():
    from rdsr_model.gvs.kinematics import compiled_kernels
    with compiled_kernels(False):
        assert not checks.compiled_checks()
    assert checks.compiled_checks() == (checks._KERNELS is not None)


def test_a_kept_jacobians_verdict_is_made_once_and_is_stabilitys(two_module, monkeypatch):
    """Along warm answers on one kept J, KeptStability gives stability()'s verdict, made once."""
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    solver = StaticsSolver(problem)
    lengths = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    answers = [solver.solve(lengths).require()]
    for k in range(1, 6):
        answers.append(solver.solve(lengths + 1e-3 * k, answers[-1]).require())
    kept = [a for a in answers[1:] if a.jacobian is answers[1].jacobian]
    assert len(kept) >= 3, 'warm answers share the kept factorisation'
    made = []
    monkeypatch.setattr(checks, '_stability_of', lambda *a: made.append(a[1]) or
                        _STABILITY_OF(*a))
    memo = checks.KeptStability(0.1)
    for answer in kept:
        check = memo(problem, answer.x, answer.lengths, answer.jacobian)
        assert check == stability(problem, answer.x, answer.lengths, answer.jacobian, 0.1)
    assert sum(jacobian is kept[0].jacobian for jacobian in made) == 1 + len(kept)
    below = checks.KeptStability(check.min_eigenvalue + 0.5)     # the kept J cannot decide
    made.clear()
    for answer in kept:
        check = below(problem, answer.x, answer.lengths, answer.jacobian)
        assert check == stability(problem, answer.x, answer.lengths)
    assert sum(jacobian is kept[0].jacobian for jacobian in made) == len(kept)    # never kept
    assert sum(jacobian is not kept[0].jacobian for jacobian in made) == 2 * len(kept)
