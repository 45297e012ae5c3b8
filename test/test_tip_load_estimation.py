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

"""Tip-load sensing: recovery, sensitivities, covariance and observability."""

import dataclasses
import functools

import numpy as np
import pytest
from scipy.stats import chi2

from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import sensor_lengths
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import LADDER
from rdsr_model.inverse import tip_load
from rdsr_model.inverse.tip_load import EstimatorOptions, MODULUS_RESOLVED
from support import CONFIG, central_difference

# The rods inextensible, as the truths here are (their springs have tests of their own).
TipLoadEstimator = functools.partial(tip_load.TipLoadEstimator, rod_compliance=False)

HANGING = [9.81, 0.0, 0.0]
S = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
STRAIGHT = np.array([0.160, 0.160, 0.160, 0.330, 0.330, 0.330])
WRENCH = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')


@pytest.fixture(scope='module')
def medium():
    """Make the two-module robot with torsion, shear and stretch (the ladder's medium rung)."""
    return RobotModel(LADDER[2].apply(load_description(CONFIG / 'rdsr_two_module.yaml')))


def truth(model, rods, wrench, frame='base', modulus_scale=(1.0, 1.0)):
    """Solve the statics under a known tip wrench; return the sensor lengths and the result."""
    problem = StaticsProblem(model, Scene(gravity=HANGING, tip_wrench=wrench, tip_frame=frame))
    problem.set_modulus_scale(modulus_scale)
    result = StaticsSolver(problem).solve(rods).require()
    return sensor_lengths(model, result.q), result


@pytest.mark.parametrize('frame', ['base', 'tip'])
def test_the_tip_wrench_rate_is_the_derivative_of_the_residual(medium, frame):
    problem = StaticsProblem(medium, Scene(gravity=HANGING, tip_frame=frame), tip_load=True)
    _, result = truth(medium, S, [0.3, -0.5, 0.8, 0.01, -0.02, 0.01], frame)

    def residual(w):
        problem.set_tip_wrench(w)
        return problem.residual(result.x, S)

    numeric = central_difference(residual, np.array([0.3, -0.5, 0.8, 0.01, -0.02, 0.01]), 1e-4)
    assert np.allclose(problem.tip_wrench_rate(result.x), numeric, rtol=1e-7, atol=1e-9)


def test_the_sensitivities_are_those_of_whole_solves(medium):
    """Rows of the fit (implicit function theorem) against finite differences of solves."""
    estimator = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(unknowns=WRENCH))
    w0 = np.array([0.4, 0.9, -0.6, 0.005, -0.01, 0.02])
    z0 = np.r_[w0 / estimator.unit, np.log([0.9, 1.15])]       # the load, then e = ln(E / E0)
    measured = sensor_lengths(medium, truth(medium, S, w0)[1].q)
    data = estimator._data(measured, None, None, None)
    _, rows, _, _ = estimator._linearise(z0, S, data, None)

    def predicted(z):
        return sensor_lengths(medium, truth(medium, S, z[:6] * estimator.unit, 'base',
                                            np.exp(z[6:]))[1].q) / 1e-4

    assert np.allclose(rows, central_difference(predicted, z0, 1e-4), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize('unknowns, wrench', [
    (('fx', 'fy', 'fz'), [0.5, 1.2, -0.8, 0, 0, 0]),
    (WRENCH, [0.5, 1.2, -0.8, 0.02, -0.03, 0.015]),
])
def test_noise_free_data_give_the_load_back(medium, unknowns, wrench):
    measured, result = truth(medium, S, wrench)
    estimator = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(
        unknowns=unknowns, prior_std=np.inf, relative_tolerance=1e-6))
    estimate = estimator.estimate(S, measured)
    assert estimate.converged, estimate.reason
    assert np.allclose(estimate.wrench, wrench, atol=1e-5)
    assert np.allclose(estimate.result.x, result.x, atol=1e-8)
    assert estimate.sensor_residual_rms < 1e-9
    again = estimator.estimate(S, measured, previous=estimate)      # warm: one linearisation
    assert again.iterations == 1 and np.allclose(again.wrench, wrench, atol=1e-5)


def test_the_covariance_matches_the_scatter(medium):
    """Over 200 noisy samples, the 95 % ellipsoid holds 90-99 % of the estimates."""
    rng = np.random.default_rng(3)
    wrench = np.array([0.3, 1.0, -0.7, 0, 0, 0])
    clean, _ = truth(medium, S, wrench)
    options = EstimatorOptions(sensor_noise=1e-4, prior_std=np.inf)
    estimator = TipLoadEstimator(medium, HANGING, options=options)
    inside, previous, errors = 0, None, []
    limit = chi2.ppf(0.95, 3)
    for _ in range(200):
        noisy = clean + options.sensor_noise * rng.standard_normal(clean.size)
        estimate = estimator.estimate(S, noisy, previous=previous)
        assert estimate.converged, estimate.reason
        error = (estimate.wrench - wrench)[:3]
        inside += error @ np.linalg.solve(estimate.covariance[:3, :3], error) <= limit
        errors.append(error)
        previous = estimate
    assert 0.90 <= inside / 200 <= 0.99
    spread = np.cov(np.array(errors).T)
    assert np.allclose(np.sqrt(np.diag(spread)), np.sqrt(np.diag(estimate.covariance[:3, :3])),
                       rtol=0.2)


@pytest.mark.parametrize('rung', [0, 2])
def test_an_unobservable_moment_is_reported_not_answered_with_noise(rung, medium):
    """
    Straight, hanging with a weight: a moment about the axis changes no sensor's length.

    The paper's strains have no torsion at all, so the moment stays unobservable under noise.
    With torsion (medium), it is unobservable where no transverse load bends the section: a
    transverse load makes the twist turn the bent section under the sensors, so noise that
    reads as one makes the moment weakly observable, and the fit says so.
    """
    model = medium if rung == 2 else RobotModel(
        LADDER[rung].apply(load_description(CONFIG / 'rdsr_two_module.yaml')))
    clean, _ = truth(model, STRAIGHT, [0.5, 0, 0, 0, 0, 0])
    options = EstimatorOptions(unknowns=('fy', 'fz', 'mx'), prior_std=1.0, modulus_std=0.0)
    estimator = TipLoadEstimator(model, HANGING, options=options)
    noise = 0.0 if rung else options.sensor_noise
    noisy = clean + noise * np.random.default_rng(5).standard_normal(clean.size)
    estimate = estimator.estimate(STRAIGHT, noisy)
    assert estimate.converged, estimate.reason
    assert estimate.observability.weak == ('1.00 mx',)
    mx_std = np.sqrt(estimate.covariance[3, 3]) / estimator.unit[3]
    if noise == 0.0:
        assert estimate.observability.singular_values[-1] < 1e-6
        assert mx_std == pytest.approx(options.prior_std, rel=1e-3)   # the prior's
        assert abs(estimate.wrench[3]) < 1e-6    # the prior's mean, not the noise
    else:               # the noise bends the fit a little: the data still add next to nothing
        assert mx_std > 0.8 * options.prior_std
        assert abs(estimate.wrench[3]) / estimator.unit[3] < 2 * mx_std
    for axis in (1, 2):                          # the transverse force is observed
        assert abs(estimate.wrench[axis]) <= 4 * np.sqrt(estimate.covariance[axis, axis]) < 0.1
    if rung == 2:
        noisy = clean + options.sensor_noise * np.random.default_rng(5).standard_normal(
            clean.size)
        weakly = estimator.estimate(STRAIGHT, noisy)
        spread = np.sqrt(np.diag(weakly.covariance))
        assert spread[3] / estimator.unit[3] > 5 * max(spread[1], spread[2])


def test_measured_rod_forces_make_the_axial_force_observable(medium):
    """The issue's figures: sensors move ~0.035 mm/N axially, rod forces 0.58 N/N."""
    clean, result = truth(medium, STRAIGHT, [1.0, 0, 0, 0, 0, 0])
    estimator = TipLoadEstimator(medium, HANGING)
    alone = estimator.estimate(STRAIGHT, clean)
    assert any(w.startswith('1.00 fx') for w in alone.observability.weak)
    forces = result.rod_forces[estimator.problem.active_index]
    both = estimator.estimate(STRAIGHT, clean, rod_forces=forces)
    # Straight and hanging, nothing bends: the moduli stay unknown, the load is observed.
    assert both.observability.weak == ('modulus of module_1', 'modulus of module_2')
    assert np.sqrt(both.covariance[0, 0]) < 0.2 * np.sqrt(alone.covariance[0, 0])


def test_sensors_not_measured_are_left_out(medium):
    measured, _ = truth(medium, S, [0.2, -0.6, 0.9, 0, 0, 0])
    estimator = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(
        prior_std=np.inf, relative_tolerance=1e-6))
    full = estimator.estimate(S, measured)
    measured[[2, 7, 15]] = np.nan
    partial = estimator.estimate(S, measured)
    assert partial.converged and np.allclose(partial.wrench, [0.2, -0.6, 0.9, 0, 0, 0], atol=1e-5)
    assert np.all(np.diag(partial.covariance)[:3] > np.diag(full.covariance)[:3])   # less data


def test_tare_offsets_are_removed(medium):
    offsets = np.random.default_rng(2).normal(scale=5e-4, size=len(medium.sensors))
    unloaded, _ = truth(medium, S, None)
    estimator = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(
        prior_std=np.inf, relative_tolerance=1e-6))
    tared = estimator.tare(S, unloaded + offsets)
    assert np.allclose(tared, offsets, atol=1e-12)
    loaded, _ = truth(medium, S, [0.2, -0.6, 0.9, 0, 0, 0])
    estimate = estimator.estimate(S, loaded + offsets, offsets=tared)
    assert np.allclose(estimate.wrench, [0.2, -0.6, 0.9, 0, 0, 0], atol=1e-5)


@pytest.mark.parametrize('kwargs, fragment', [
    ({'measured': np.zeros(5)}, 'sensors: expected 18 lengths in m (S1..S18; NaN: not measured'),
    ({'measured': np.full(18, np.nan)}, 'at least one measured'),
    ({'measured': np.r_[np.inf, np.full(17, 0.05)]}, 'sensors: expected 18 lengths'),
    ({'rod_forces': np.zeros(2)}, 'rod_forces: expected 6 finite forces in N (rod_1'),
    ({'offsets': np.zeros(3)}, 'offsets: expected 18 finite values in m'),
])
def test_bad_measurements_name_the_field(medium, kwargs, fragment):
    args = dict(measured=np.full(18, 0.05), rod_forces=None, offsets=None)
    args.update(kwargs)
    estimator = TipLoadEstimator(medium, HANGING)
    with pytest.raises(ValueError, match=fragment.replace('(', r'\(')):
        estimator.estimate(S, args['measured'], args['rod_forces'], args['offsets'])


def test_options_are_checked():
    with pytest.raises(ValueError, match="unknowns: \\['fx', 'tz'\\]; accepted"):
        EstimatorOptions(unknowns=('fx', 'tz'))
    with pytest.raises(ValueError, match='sensor_noise: 0.0; accepted range'):
        EstimatorOptions(sensor_noise=0.0)


@pytest.mark.parametrize('frame', ['base', 'tip'])
def test_the_tip_wrench_rate_is_six_unit_loads_in_one_call(medium, frame):
    """The batched rate against one generalized_load call per unit wrench, compiled or not."""
    from rdsr_model.gvs.kinematics import compiled_kernels, generalized_load
    problem = StaticsProblem(medium, Scene(gravity=HANGING, tip_frame=frame), tip_load=True)
    x = truth(medium, S, [0.3, -0.5, 0.8, 0.01, -0.02, 0.01], frame)[1].x
    point, kind = problem._tip
    for compiled in (True, False):
        with compiled_kernels(compiled):
            rate = problem.tip_wrench_rate(x)
            for i, unit in enumerate(np.eye(6)):
                rows = [np.zeros((problem.tree.size, 6)) for _ in range(2)]
                rows[kind][problem._stations[point]] = np.concatenate([unit[3:], unit[:3]])
                single = generalized_load(problem.tree, x[:problem.dof], medium.base, *rows,
                                          False)[0]
                assert np.allclose(rate[:problem.dof, i], -single, rtol=0, atol=1e-12)
            # some of the columns, in the order asked: those of all six
            assert np.array_equal(problem.tip_wrench_rate(x, (4, 0, 2)), rate[:, [4, 0, 2]])
    assert not rate[problem.dof:].any()


def test_warm_estimates_are_solved_at_the_wrench_they_report(medium):
    """Along a slow stream, warm estimates: the shape solves the statics at the wrench."""
    rng = np.random.default_rng(11)
    estimator = TipLoadEstimator(medium, HANGING)
    problem = StaticsProblem(medium, Scene(gravity=HANGING), tip_load=True)
    previous = None
    for step in range(6):
        rods = S + 1e-3 * step * np.array([1, -1, 0.5, -0.5, 1, 0])
        wrench = np.array([0.3 + 0.02 * step, -0.5, 0.6 - 0.02 * step, 0, 0, 0])
        clean = truth(medium, rods, wrench)[0]
        measured = clean + 1e-4 * rng.standard_normal(clean.size)
        estimate = estimator.estimate(rods, measured, previous=previous)
        cold = estimator.estimate(rods, measured)
        assert estimate.converged and cold.converged
        problem.set_tip_wrench(estimate.wrench)
        problem.set_modulus_scale(estimate.modulus_scale)
        assert problem.scaled_norm(problem.residual(estimate.result.x, rods)) <= 1e-10
        spread = np.sqrt(np.diag(estimate.covariance))[:3]
        tolerance = estimator.options.relative_tolerance * spread     # each within it
        assert np.all(np.abs(estimate.wrench - cold.wrench)[:3] <= 3 * tolerance)
        # the moduli, weakly fixed, within the fit's tolerance: the covariance moves with them
        assert np.allclose(estimate.covariance, cold.covariance, rtol=0.05, atol=1e-12)
        previous = estimate


def test_the_warm_up_estimates_no_load_near_rest_and_leaves_the_estimator_as_it_was(
        medium, monkeypatch):
    """The warm-up's estimates are of an unloaded robot; without an equilibrium, none."""
    estimator = TipLoadEstimator(medium, HANGING)
    estimator.problem.set_tip_wrench([0.3, 0, 0, 0, 0, 0])
    version = estimator.problem.load_version
    warm = estimator.warm_up()
    assert warm.converged and np.max(np.abs(warm.wrench)) < 1e-6
    assert estimator.problem.load_version == version    # its own problem untouched
    failed = dataclasses.replace(StaticsSolver(estimator.problem).solve(
        estimator.problem.rest_lengths), converged=False, x=None)
    monkeypatch.setattr(StaticsSolver, 'solve', lambda *args, **kwargs: failed)
    assert estimator.warm_up() is None


def test_a_wrong_modulus_is_found_with_the_load(medium):
    """Truth 15 % softer and 20 % stiffer than described: the fit finds both, and the load."""
    scale, wrench = np.array([0.85, 1.2]), np.array([0.5, 1.2, -0.8, 0, 0, 0])
    measured, result = truth(medium, S, wrench, modulus_scale=scale)
    forces = result.rod_forces[result.rod_forces != 0.0]
    options = EstimatorOptions(relative_tolerance=1e-6)
    estimate = TipLoadEstimator(medium, HANGING, options=options).estimate(S, measured, forces)
    assert estimate.converged, estimate.reason
    assert np.allclose(estimate.wrench, wrench, atol=1e-3)          # the priors pull a little
    assert np.allclose(estimate.modulus_scale, scale, rtol=1e-3)
    assert np.all(estimate.observability.modulus_resolution < 0.5)
    assert estimate.observability.weak == () and estimate.misfit < 0.05
    low, high = estimate.modulus_interval().T
    assert np.all((low < scale) & (scale < high))
    exact = TipLoadEstimator(medium, HANGING, options=dataclasses.replace(
        options, modulus_std=0.0)).estimate(S, measured, forces)       # the description's
    assert np.max(np.abs(exact.wrench - wrench)) > 0.5 and not exact.plausible
    assert np.array_equal(exact.modulus_scale, [1.0, 1.0])


def test_a_weakly_observable_modulus_stays_at_its_prior_and_widens_the_covariance(medium):
    """
    Straight, hanging, a transverse tip force, the sensors alone: a bend scales as f / E.

    The data fix the moduli to about 0.6 of the prior's spread (through the weight) and leave
    the rest to the prior: the fit stays at the prior, and the force's spread grows.
    """
    prior = np.array([1.1, 0.9])
    clean, _ = truth(medium, STRAIGHT, [0, 0.5, 0, 0, 0, 0], modulus_scale=prior)
    free = TipLoadEstimator(medium, HANGING).estimate(STRAIGHT, clean, modulus_prior=prior)
    fixed = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(
        modulus_std=0.0)).estimate(STRAIGHT, clean, modulus_prior=prior)
    assert np.allclose(free.modulus_scale, prior, rtol=1e-6)
    assert np.all(free.observability.modulus_resolution > MODULUS_RESOLVED)
    assert free.observability.weak[-2:] == ('modulus of module_1', 'modulus of module_2')
    assert np.array_equal(fixed.modulus_scale, prior)
    assert np.allclose(free.wrench, fixed.wrench, atol=1e-6)
    assert np.all(np.diag(free.covariance)[:3] >= np.diag(fixed.covariance)[:3] * (1 - 1e-3))
    assert np.diag(free.covariance)[1] > 1.5 * np.diag(fixed.covariance)[1]


@pytest.mark.parametrize('prior', [[1.0], [1.0, 0.0], [1.0, np.nan]])
def test_a_bad_modulus_prior_names_the_field(medium, prior):
    estimator = TipLoadEstimator(medium, HANGING)
    with pytest.raises(ValueError, match=r'modulus_prior: expected 2 scales in \(0, inf\) '
                                         r'\(module_1, module_2\)'):
        estimator.estimate(S, np.full(18, 0.05), modulus_prior=prior)
    with pytest.raises(ValueError, match='modulus_std: 2.0; accepted range'):
        EstimatorOptions(modulus_std=2.0)


class Clock:
    """A clock read by the estimator and its solver: each reading one tick after the last."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        self.now += 1.0
        return self.now


@pytest.mark.parametrize('ticks, outcome', [(5, 'failed'), (30, 'moduli skipped'),
                                            (80, 'converged')])
def test_an_estimate_past_its_time_budget_stops_and_says_what_it_skipped(
        medium, monkeypatch, ticks, outcome):
    """
    On a clock of readings (the whole cold estimate takes 37): bounded, what was left named.

    5: the load's fit stops after its first iteration; 30: the load's fit is done and the
    moduli's is skipped; 80: the estimate, as without a budget.
    """
    from rdsr_model.gvs import solver as solver_module
    from rdsr_model.inverse import tip_load
    measured, _ = truth(medium, S, [0.5, 1.2, -0.8, 0, 0, 0])
    unlimited = TipLoadEstimator(medium, HANGING).estimate(S, measured)
    clock = Clock()
    monkeypatch.setattr(solver_module, 'time', clock)
    monkeypatch.setattr(tip_load, 'time', clock)
    estimator = TipLoadEstimator(medium, HANGING, options=EstimatorOptions(time_budget=ticks))
    estimate = estimator.estimate(S, measured)
    assert clock.now <= ticks + 20                 # past the deadline: the step under way
    if outcome == 'converged':
        assert estimate.reason == 'converged'
        assert np.array_equal(estimate.wrench, unlimited.wrench)
    elif outcome == 'moduli skipped':
        assert estimate.converged and estimate.reason == (
            'converged with the moduli at their prior; their fit skipped: gave up at the time '
            f'budget of the estimate, {1e3 * ticks:g} ms')
        assert estimate.modulus_covariance.size == 0        # the load's fit alone
    else:
        assert not estimate.converged and estimate.reason == (
            f'gave up at the time budget of the estimate, {1e3 * ticks:g} ms after 1 iteration')


def test_rows_of_a_jacobian_factored_at_other_moduli_are_corrected_for_them(medium):
    """
    J factored at the moduli s0, the rows at the solution for s1 (3 % off): corrected, nearer.

    Corrected for K's change, the part of J's change the moduli make directly, the rows are
    nearer J's there (the rest is the state's move: 1.8 % of the largest row against 3 %).
    """
    estimator = TipLoadEstimator(medium, HANGING)
    wrench = np.array([0.3, -0.5, 0.6, 0, 0, 0])
    data = estimator._data(truth(medium, S, wrench)[0], None, None, None)
    before, after = np.array([1.0, 1.0]), np.array([1.03, 0.97])
    z = np.concatenate([wrench[:3], np.log(before)])
    stale = estimator._linearise(z, S, data, None)[0]
    z[3:] = np.log(after)
    exact = estimator._linearise(z, S, data, stale)
    moved = dataclasses.replace(exact[0], warm_start=dataclasses.replace(
        exact[0].warm_start, factor=stale.warm_start.factor))
    uncorrected = estimator._measure(moved, data, True)[1]
    corrected = estimator._measure(moved, data, True, factored_at=before)[1]
    size = np.max(np.abs(exact[1]))
    assert np.max(np.abs(uncorrected - exact[1])) > 5e-3 * size
    assert np.max(np.abs(corrected - exact[1])) < 0.7 * np.max(np.abs(uncorrected - exact[1]))


def test_warm_estimates_agree_on_the_compiled_kernels_and_on_numpy(medium):
    """The chord steps compiled (with Broyden's updates) or in numpy: one estimate."""
    from rdsr_model.gvs.kinematics import compiled_kernels
    rng = np.random.default_rng(5)
    wrench = np.array([0.3, -0.5, 0.6, 0, 0, 0])
    streams = [(S + 1e-3 * step * np.array([1, -1, 0.5, -0.5, 1, 0]),
                truth(medium, S + 1e-3 * step * np.array([1, -1, 0.5, -0.5, 1, 0]), wrench)[0]
                + 1e-4 * rng.standard_normal(18)) for step in range(3)]
    answers = []
    for compiled in (True, False):
        with compiled_kernels(compiled):
            estimator, previous = TipLoadEstimator(medium, HANGING), None
            for rods, measured in streams:
                previous = estimator.estimate(rods, measured, previous=previous)
                assert previous.converged and previous.iterations <= 4
            answers.append(previous)
    ours, theirs = answers
    spread = np.sqrt(np.diag(theirs.covariance))[:3]
    assert np.all(np.abs(ours.wrench - theirs.wrench)[:3] <= 0.03 * spread)
    assert np.allclose(ours.covariance, theirs.covariance, rtol=0.05, atol=1e-12)
