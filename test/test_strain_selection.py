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

"""Strain presets and the auto selection, against the full six-strain model."""

import numpy as np
import pytest

from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import ShapeSampler, sensor_lengths
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import FULL, LADDER, PAPER, StrainSet, embedding, ladder_of
from rdsr_model.gvs.strain_selection import (CARRY_LIMIT, CHECK_LENGTH, RECHECK_LENGTH,
                                             STALE_SHARE, Estimate, StrainSelector)
from rdsr_model.maths.units import GRAM_FORCE
from support import CONFIG

HANGING = [9.81, 0.0, 0.0]
STRAIGHT = np.array([0.160, 0.160, 0.160, 0.330, 0.330, 0.330])
S = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
SCENES = {   # name: rods, gravity, tip force (N, base axes)
    'straight, hanging, 200 gf side load': (STRAIGHT, HANGING, [0, 200 * GRAM_FORCE, 0]),
    'S, hanging, 300 gf side load': (S, HANGING, [0, 0, 300 * GRAM_FORCE]),
    'S, hanging, gravity only': (S, HANGING, [0, 0, 0]),
    'S, no loads': (S, [0, 0, 0], [0, 0, 0]),
}


def inextensible(gravity):
    """Return the scene of the strain tests: the rods inextensible, as the errors are taken."""
    return Scene(gravity=gravity, rod_compliance=False)


@pytest.fixture(scope='module')
def description():
    return load_description(CONFIG / 'rdsr_two_module.yaml')


def tip_of(description, strains, rods, gravity, force):
    """Solve cold (on the load path) with a strain set; return the tip (m) and the result."""
    model = RobotModel(strains.apply(description))
    wrench = np.r_[force, 0, 0, 0] if np.any(force) else None
    problem = StaticsProblem(model, Scene(gravity=gravity, tip_wrench=wrench))
    result = StaticsSolver(problem).solve(rods).require()
    return ShapeSampler(model, 2).poses(result.q)[1][:3, 3], result


@pytest.fixture(scope='module')
def errors(description):
    """Tip and largest sensor-length error (m) of each rung against full, per scene."""
    out = {}
    for name, (rods, gravity, force) in SCENES.items():
        solved = [tip_of(description, rung, rods, gravity, force) for rung in LADDER]
        sensors = [sensor_lengths(result.problem.model, result.q) for _, result in solved]
        out[name] = [(float(np.linalg.norm(tip - solved[-1][0])),
                      float(np.abs(lengths - sensors[-1]).max()))
                     for (tip, _), lengths in zip(solved, sensors)]
    return out


def test_the_presets(description):
    assert [s.name for s in LADDER] == ['paper', 'shear', 'medium', 'full']
    assert ladder_of('auto') == LADDER and ladder_of('paper') == (PAPER,)
    assert ladder_of('full') == (FULL,) and ladder_of('medium') == (LADDER[2],)
    assert RobotModel(PAPER.apply(description)).dof == 18       # the paper's 18 DOF
    assert RobotModel(FULL.apply(description)).dof == 2 * (5 + 12 + 4 + 10)
    assert PAPER.label() == 'b3 e0 n4' and FULL.label() == 'tw4 b5 e3 sh4 n8'
    with pytest.raises(ValueError, match="strains: 'fast'; accepted: auto, paper, shear, "
                                         "medium, full, custom"):
        ladder_of('fast')


def test_each_rung_is_nested_in_the_next(description):
    models = [RobotModel(s.apply(description)) for s in LADDER]
    for low, high in zip(models, models[1:]):
        columns = embedding(low, high)
        assert len(set(columns)) == low.dof
        names = high.coordinate_names()
        assert [names[c] for c in columns] == low.coordinate_names()
    with pytest.raises(ValueError, match='is not a coordinate of the richer model'):
        embedding(models[-1], models[0])


def test_an_embedded_answer_is_the_same_strain_field(description):
    low, high = (RobotModel(s.apply(description)) for s in (PAPER, FULL))
    q = np.random.default_rng(1).normal(scale=0.1, size=low.dof)
    q_high = np.zeros(high.dof)
    q_high[embedding(low, high)] = q
    x = np.linspace(0.0, 0.160, 7)
    assert np.allclose(high.phi(0, x) @ q_high, low.phi(0, x) @ q, atol=1e-14)


def test_the_paper_strains_miss_shear_and_torsion_under_load(description, errors):
    """The issue's measurements: 13.3 mm straight; shear alone closes that, not the S case."""
    paper_error = errors['straight, hanging, 200 gf side load'][0][0]
    assert paper_error == pytest.approx(13.3e-3, abs=0.1e-3)
    shear_only = StrainSet.of('shear only', 4, stretch=0, bend_y=3, bend_z=3, shear_y=1,
                              shear_z=1)
    rods, gravity, force = SCENES['straight, hanging, 200 gf side load']
    full_tip = tip_of(description, FULL, rods, gravity, force)[0]
    tip = tip_of(description, shear_only, rods, gravity, force)[0]
    assert np.linalg.norm(tip - full_tip) < 0.2e-3
    rods, gravity, force = S, HANGING, [300 * GRAM_FORCE, 0, 0]      # the hanging weight
    full_tip = tip_of(description, FULL, rods, gravity, force)[0]
    assert np.linalg.norm(tip_of(description, PAPER, rods, gravity, force)[0]
                          - full_tip) == pytest.approx(61.7e-3, abs=0.3e-3)
    assert np.linalg.norm(tip_of(description, shear_only, rods, gravity, force)[0]
                          - full_tip) > 1e-3
    assert max(errors['S, no loads'][0]) < 1e-6      # unloaded, the rods fix the shape


@pytest.mark.parametrize('scene', list(SCENES))
def test_the_estimate_tracks_the_error(description, errors, scene):
    rods, gravity, force = SCENES[scene]
    selector = StrainSelector(description, inextensible(gravity), SolverOptions(), LADDER)
    frame, wrench = ('base', np.r_[force, 0, 0, 0]) if np.any(force) else (None, None)
    for k in range(len(LADDER) - 1):
        result = selector._solve(k, rods, frame, wrench, None)
        estimate = selector._estimate(k, result, rods, frame, wrench)
        for guess, actual in zip(estimate, errors[scene][k]):
            if actual < 5e-4:        # near the tolerances: close
                assert guess == pytest.approx(actual, rel=0.15, abs=5e-6)
            else:                    # far: the right size
                assert 0.5 * actual < guess < 2 * actual


@pytest.mark.parametrize('sensor_tolerance', [1e-4, 0.0])
@pytest.mark.parametrize('scene', list(SCENES))
def test_auto_picks_the_cheapest_rung_within_the_tolerances(
        description, errors, scene, sensor_tolerance):
    rods, gravity, force = SCENES[scene]
    tolerance = 5e-4
    cheapest = next(k for k, (tip, sensors) in enumerate(errors[scene])
                    if tip < tolerance and (sensor_tolerance == 0 or sensors < sensor_tolerance))
    selector = StrainSelector(description, inextensible(gravity), SolverOptions(), LADDER,
                              tolerance, sensor_tolerance)
    chosen = selector.solve(rods, 'base', np.r_[force, 0, 0, 0])
    assert chosen.decided and chosen.rung == cheapest
    assert chosen.estimate.tip <= tolerance and selector.within(chosen.estimate)
    _, direct = tip_of(description, LADDER[cheapest], rods, gravity, force)
    assert np.allclose(chosen.result.x, direct.x, atol=1e-8)


def test_decisions_wait_for_a_material_change(description):
    selector = StrainSelector(description, inextensible(HANGING), SolverOptions(), LADDER)
    wrench = np.r_[0, 0, 2.0, 0, 0, 0]
    first = selector.solve(S, 'base', wrench)
    assert first.decided

    def decided(rods, frame, load):
        return selector.solve(rods, frame, load, first.result).decided

    assert not decided(S, 'base', wrench)
    assert not decided(S + 0.5 * RECHECK_LENGTH, 'base', wrench)
    assert not decided(S, 'base', 1.05 * wrench)
    assert decided(S, 'base', 1.2 * wrench)         # each decision is the next reference
    assert decided(S, 'tip', 1.2 * wrench)
    assert decided(S, None, None)
    assert not decided(S, 'base', np.zeros(6))      # a zero load is no load
    moved = selector.solve(S + 1.5 * RECHECK_LENGTH, None, None, first.result)
    assert moved.checked and not moved.decided      # the rods alone: a check
    assert not selector.solve(S + 2 * RECHECK_LENGTH, None, None, first.result).checked


def walk(steps: int, seed: int) -> np.ndarray:
    """Return rod commands moving by 1 mm per rod per step, about S."""
    moves = np.random.default_rng(seed).choice([-1e-3, 1e-3], size=(steps, S.size))
    return S + 0.02 * np.tanh(np.cumsum(moves, axis=0) / 0.02)


def test_a_check_estimates_as_a_decision_does(description):
    """Two chord steps on the last factorisation give the Newton step's estimate, or J anew."""
    selector = StrainSelector(description, inextensible(HANGING), SolverOptions(), LADDER)
    wrench = np.r_[0, 2.0, 0, 0, 0, 0]
    last = selector.solve(S, 'base', wrench).result
    factor, reused = selector._factor, 0
    for rods in walk(40, 3)[::4]:
        last = selector._solve(selector.current, rods, 'base', wrench, last)
        exact = selector._estimate(selector.current, last, rods, 'base', wrench)
        chord, used = selector._estimated(selector.current, last, rods, 'base', wrench, factor)
        assert abs(chord.tip - exact.tip) <= STALE_SHARE * selector.tolerance
        assert abs(chord.sensors - exact.sensors) <= STALE_SHARE * selector.tolerance
        if used[1] is factor[1]:        # the same factorisation, stepped with
            reused += 1
            assert chord.tip == pytest.approx(exact.tip, rel=0.3, abs=2e-6)
        factor = used
    assert reused >= 5


@pytest.mark.parametrize('sensor_tolerance', [1e-4, 0.0])
def test_a_walk_under_a_fixed_load_stays_within_the_tolerance_and_decides_once(
        description, sensor_tolerance):
    """
    60 steps of 1 mm under 300 gf; every answer against full's, solved along the same walk.

    Without the sensor tolerance, the first rung chosen is near its tip tolerance (0.44 mm),
    and the walk takes it beyond: a check must find that and climb.
    """
    rods, tolerance = walk(60, 5), 5e-4
    wrench = np.r_[0, 0, 300 * GRAM_FORCE, 0, 0, 0]
    full = StaticsSolver(StaticsProblem(RobotModel(FULL.apply(description)), Scene(
        gravity=HANGING, tip_wrench=wrench, rod_compliance=False)))
    sampler, truth, last = ShapeSampler(full.problem.model, 2), [], None
    for command in rods:
        last = full.solve(command, last).require()
        truth.append(sampler.poses(last.q)[1][:3, 3])
    selector = StrainSelector(description, inextensible(HANGING), SolverOptions(), LADDER,
                              tolerance, sensor_tolerance)
    answers, chosen = [], None
    for command in rods:
        chosen = selector.solve(command, 'base', wrench, chosen and chosen.result)
        answers.append(chosen)
    errors = [np.linalg.norm(selector.rung(a.rung).tip(a.result.q) - t)
              for a, t in zip(answers, truth)]
    assert all(a.result.converged for a in answers)
    assert max(errors) <= 1.1 * tolerance
    assert answers[0].decided and sum(a.decided for a in answers[1:]) <= 1
    assert 1 <= sum(a.checked for a in answers) <= 10
    if sensor_tolerance == 0.0:
        assert answers[-1].rung > answers[0].rung and 0.8 * tolerance < errors[0]


def test_a_rung_beyond_the_tolerances_is_not_tried_again_at_the_same_load(description):
    selector = StrainSelector(description, inextensible(HANGING), SolverOptions(), LADDER)
    wrench = np.r_[0, 0, 300 * GRAM_FORCE, 0, 0, 0]
    first = selector.solve(S, 'base', wrench)
    assert first.rung > 0
    tried = []
    solve = selector._solve
    selector._solve = lambda k, *args: tried.append(k) or solve(k, *args)
    heavier = selector.solve(S, 'base', 1.3 * wrench, first.result)
    assert heavier.decided and heavier.rung >= first.rung
    tried.clear()
    back = selector.solve(S, 'base', wrench, heavier.result)
    assert back.decided and back.rung == heavier.rung
    assert first.rung - 1 not in tried
    tried.clear()
    far = selector.solve(S + 1.5 * CHECK_LENGTH, 'base', 1.3 * wrench, back.result)
    assert far.decided and min(tried) < far.rung     # elsewhere: tried again


def test_a_fixed_preset_never_estimates(description):
    selector = StrainSelector(description, inextensible(HANGING), SolverOptions(), (PAPER,))
    chosen = selector.solve(S, 'base', np.r_[0, 0, 2.0, 0, 0, 0])
    assert chosen.estimate is None and chosen.strains is PAPER
    _, direct = tip_of(description, PAPER, S, HANGING, [0, 0, 2.0])
    assert np.allclose(chosen.result.x, direct.x, atol=1e-10)


@pytest.mark.parametrize('rods, gravity, force', list(SCENES.values()) + [
    (np.array([0.160, 0.145, 0.160, 0.290, 0.290, 0.320]), [0, 0, -9.81], [0, 0, -2.94])])
def test_a_warm_start_from_another_rung_reaches_the_same_answer(
        description, rods, gravity, force):
    """
    Climbing starts from an answer below within CARRY_LIMIT: it lands where the load path does.

    The last scene is the issue's hard case, where the paper's answer is 286 mm off and
    Newton from it lands on another equilibrium.
    """
    selector = StrainSelector(description, inextensible(gravity), SolverOptions(), LADDER)
    frame, wrench = ('base', np.r_[force, 0, 0, 0]) if np.any(force) else (None, None)
    below = selector._solve(0, rods, frame, wrench, None)
    for k in range(1, len(LADDER)):
        cold = selector._solve(k, rods, frame, wrench, None)
        if selector._estimate(k - 1, below, rods, frame, wrench).tip <= CARRY_LIMIT:
            carried = selector._solve(k, rods, frame, wrench, below)
            assert np.allclose(carried.x, cold.x, atol=1e-8)
        below = cold
    back = selector._solve(0, rods, frame, wrench, cold)
    assert np.allclose(back.x, selector._solve(0, rods, frame, wrench, None).x, atol=1e-8)


def test_a_climb_to_the_top_from_the_estimates_step_lands_where_the_load_path_does(description):
    """solve_from: chord steps from the estimate's Newton step, on its factorisation."""
    rods, gravity, force = SCENES['S, hanging, 300 gf side load']
    selector = StrainSelector(description, inextensible(gravity), SolverOptions(), LADDER)
    frame, wrench, top = 'base', np.r_[force, 0, 0, 0], len(LADDER) - 1
    below = selector._solve(top - 1, rods, frame, wrench, None)
    estimate, (_, factor, stepped) = selector._estimated(top - 1, below, rods, frame, wrench)
    assert estimate.tip <= CARRY_LIMIT
    solver = selector.rung(top).solver(frame, wrench)
    climbed = solver.solve_from(rods, stepped, factor)
    cold = selector._solve(top, rods, frame, wrench, None)
    assert climbed.converged and np.allclose(climbed.x, cold.x, atol=1e-8)
    assert climbed.jacobian_evaluations == 1 and climbed.continuation_steps == 0   # J at the end
    # From far away the chord steps do not converge: a solve from it as a guess answers.
    far = solver.solve_from(rods, np.zeros_like(stepped), factor)
    assert far.converged and np.allclose(far.x, cold.x, atol=1e-8)


def test_an_estimate_beyond_the_tolerances_is_a_warning_that_says_by_how_much():
    description = load_description(CONFIG / 'rdsr_two_module.yaml')
    selector = StrainSelector(description, Scene(), SolverOptions(), LADDER, 5e-4, 1e-4)
    assert selector.beyond_tolerance(None) is None
    assert selector.beyond_tolerance(Estimate(4e-4, 5e-5)) is None
    assert selector.beyond_tolerance(Estimate(3.5e-3, 5e-5)) == (
        'strains: estimated errors against the full strain model, tip 3.5 mm and sensors '
        '0.05 mm, beyond strain_tolerance 0.5 mm or strain_sensor_tolerance 0.1 mm')


def test_the_rods_become_springs_where_their_stretch_moves_the_tip_beyond_the_tolerance(
        description):
    """S hanging under 300 gf: the rods' stretch is about a mm at the tip; then springs."""
    rods, gravity, force = SCENES['S, hanging, 300 gf side load']
    wrench = np.r_[force, 0, 0, 0]
    auto = StrainSelector(description, Scene(gravity=gravity), SolverOptions(), (PAPER,))
    chosen = auto.solve(rods, 'base', wrench)
    assert chosen.decided and chosen.result.problem.rod_compliance and auto.rods.springs
    assert 5e-4 < chosen.compliance_effect < 3e-3
    springs = StaticsProblem(RobotModel(PAPER.apply(description)),
                             Scene(gravity=gravity, tip_wrench=wrench, rod_compliance=True))
    direct = StaticsSolver(springs).solve(rods).require()
    assert np.allclose(chosen.result.x, direct.x, atol=1e-9)
    later = auto.solve(STRAIGHT, None, None, chosen.result)   # for good, unloaded too
    assert later.result.problem.rod_compliance
    kept = StrainSelector(description, inextensible(gravity), SolverOptions(), (PAPER,))
    off = kept.solve(rods, 'base', wrench)
    assert not off.result.problem.rod_compliance
    assert off.compliance_effect == pytest.approx(chosen.compliance_effect, rel=1e-9)
    assert kept.rods.warning(off.result.problem).startswith('rods: their stretch (EA) would')
    assert auto.rods.warning(chosen.result.problem) is None
    light = StrainSelector(description, Scene(), SolverOptions(), (PAPER,))
    unloaded = light.solve(STRAIGHT)
    assert not unloaded.result.problem.rod_compliance and unloaded.compliance_effect < 1e-9
