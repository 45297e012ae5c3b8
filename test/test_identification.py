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
Material identification: IFT sensitivities against whole solves, recovery, Table I, errors.

The simulated sessions use the paper's 18-DOF strains for the truth and the fit alike, so
that a noise-free fit must give the truth back to the solver's tolerance.
"""

import json

import numpy as np
import pytest

from support import CONFIG, central_difference

from rdsr_model.cli import main
from rdsr_model.cores import messages as msgs
from rdsr_model.gvs.description import load_description
from rdsr_model.inverse.identification import (Identification, IdentificationOptions, Observation,
                                               resolve_parameter, start_values)
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.strain_presets import LADDER, PAPER
from rdsr_model.gvs.yaml_config import ConfigError, read_yaml
from rdsr_model.maths.units import GRAM_FORCE
from rdsr_model.offline.bag_io import bag_writer
from rdsr_model.offline.identification import TABLE_MAX_LOAD_GF, read_session, read_table
from rdsr_model.offline.session import GRAVITY, SessionOptions, simulate_session

TWO = CONFIG / 'rdsr_two_module.yaml'
ONE = CONFIG / 'rdsr_one_module.yaml'
TABLE = CONFIG.parent / 'data' / 'table_i.csv'
E, RHO, NU = ('robot.links.*.body.youngs_modulus', 'robot.links.*.body.density',
              'robot.links.*.body.poisson_ratio')
TRUTH = {'youngs_modulus': 1.5e5, 'density': 1250.0}


def write_session(path, noisy: bool, seed: int = 3, strains=PAPER, poisson_ratio=None):
    """Write a small session (3 configurations x 4 loads) of a robot stiffer and heavier."""
    changes = dict(TRUTH, **({'poisson_ratio': poisson_ratio} if poisson_ratio else {}))
    truth = tuple(f'robot.links.{m}.body.{k}={v}' for m in ('module_1', 'module_2')
                  for k, v in changes.items())
    options = SessionOptions(
        configurations=3, seed=seed, calibration_steps_mm=(0.0, 1.0), truth_strains=strains,
        camera_noise_m=1.5e-3 if noisy else 0.0, voltage_noise_v=2e-3 if noisy else 0.0,
        drift_v_per_s=0.0, gain_spread=0.0, offset_spread=0.0, truth_overrides=truth)
    simulate_session(path, options, overwrite=True)
    return path


@pytest.fixture(scope='module')
def clean_bag(tmp_path_factory):
    return write_session(tmp_path_factory.mktemp('clean') / 'session.mcap', noisy=False)


def observations(bag, calibration=True, strains=PAPER):
    model = RobotModel(strains.apply(load_description(TWO)))
    return read_session(bag, model, CONFIG / 'pss_calibration.yaml' if calibration else None)


def test_the_session_is_read_without_its_calibration_phase(clean_bag):
    obs = observations(clean_bag)
    assert len(obs) == 12
    assert [o.load_gf for o in obs[:4]] == [0.0, 100.0, 200.0, 300.0]
    assert np.allclose(obs[1].tip_wrench, [100 * GRAM_FORCE, 0, 0, 0, 0, 0])
    assert all(o.sensors is not None and o.sensors.size == 18 for o in obs)


def test_tip_rows_match_differences_of_the_tip():
    data = read_yaml(TWO)
    obs = [Observation(np.array([0.15, 0.16, 0.18, 0.31, 0.31, 0.34]), np.zeros(6),
                       np.zeros(3))]
    fit = Identification(data, [resolve_parameter(data, E)], obs, GRAVITY,
                         IdentificationOptions(strains=PAPER))
    q = np.random.default_rng(0).normal(0.0, 2.0, 18)
    analytic = fit._tip(q, jacobian=True)[1]
    assert np.allclose(analytic, central_difference(lambda v: fit._tip(v)[0], q), atol=1e-8)


@pytest.mark.parametrize('strains, names', [(PAPER, (E, RHO)), (LADDER[1], (E, RHO, NU))])
def test_sensitivities_match_differences_of_whole_solves(clean_bag, strains, names):
    """The IFT rows d(whitened residual)/dtheta against central differences of full solves."""
    data = read_yaml(TWO)
    if NU in names:     # away from the bound, so that both sides can be solved
        for link in (0, 2):
            data['robot']['links'][link]['body']['poisson_ratio'] = 0.3
    parameters = [resolve_parameter(data, name) for name in names]
    obs = observations(clean_bag)[1:3]
    fit = Identification(data, parameters, obs, GRAVITY, IdentificationOptions(strains=strains))
    theta = fit.theta_of(start_values(data, parameters))
    results, _, rows = fit.evaluate(theta)

    def residual(t):
        return fit.evaluate(t, results, rows=False)[1]

    numeric = central_difference(residual, theta, eps=1e-5)
    scale = np.abs(numeric).max(axis=0)
    assert np.all(scale > 0)
    assert np.allclose(rows / scale, numeric / scale, atol=1e-6)
    # dq/dtheta itself, observation by observation.
    _, rates = fit.state_sensitivities(theta, results)
    for i, rate in enumerate(rates):
        def solved_q(t):
            return fit.evaluate(t, results, rows=False)[0][i].q

        numeric = central_difference(solved_q, theta, eps=1e-5)
        scale = np.abs(numeric).max()
        assert np.allclose(rate[:numeric.shape[0]] / scale, numeric / scale, atol=1e-6)


def test_a_noise_free_session_gives_the_truth_back(clean_bag):
    data = read_yaml(TWO)
    parameters = [resolve_parameter(data, name) for name in (E, RHO)]
    fit = Identification(data, parameters, observations(clean_bag), GRAVITY,
                         IdentificationOptions(strains=PAPER)).run()
    assert fit.converged and not fit.unidentifiable
    truth = np.array([TRUTH['youngs_modulus'], TRUTH['density']])
    assert np.all(np.abs(fit.values / truth - 1.0) < 0.01)
    assert np.all(np.abs(fit.values / fit.start - 1.0) > 0.1)     # it had to move
    assert fit.tip_rms_m < 1e-7 and fit.sensor_rms_m < 1e-8


def test_with_shear_and_torsion_modelled_the_poisson_ratio_is_identified(tmp_path):
    """Torsion and shear (G = E / 2 (1 + nu)) change the tip and the sensors: nu comes back."""
    shear = LADDER[1]
    bag = write_session(tmp_path / 'nu.mcap', noisy=False, strains=shear, poisson_ratio=0.3)
    data = read_yaml(TWO)
    parameters = [resolve_parameter(data, name) for name in (E, RHO, NU)]
    fit = Identification(data, parameters, observations(bag, strains=shear), GRAVITY,
                         IdentificationOptions(strains=shear)).run()
    assert fit.converged and not fit.unidentifiable and not fit.at_bound
    assert fit.start[2] == 0.5
    truth = np.array([TRUTH['youngs_modulus'], TRUTH['density'], 0.3])
    assert np.all(np.abs(fit.values / truth - 1.0) < 0.01)


def test_a_noisy_session_has_the_truth_in_its_intervals(tmp_path):
    data = read_yaml(TWO)
    parameters = [resolve_parameter(data, name) for name in (E, RHO)]
    bag = write_session(tmp_path / 'noisy.mcap', noisy=True)
    fit = Identification(data, parameters, observations(bag, calibration=False), GRAVITY,
                         IdentificationOptions(strains=PAPER)).run()
    truth = np.array([TRUTH['youngs_modulus'], TRUTH['density']])
    assert fit.converged and fit.noise == 'estimated from the residuals'
    assert np.all((fit.interval[:, 0] < truth) & (truth < fit.interval[:, 1]))
    # The noise scale comes back: the camera's 1.5 mm per axis.
    assert 1.0e-3 < fit.tip_rms_m < 2.0e-3
    # Informative: narrower than the value (3 configurations; 0.35-0.93 of it over 8 seeds).
    assert np.all(fit.interval[:, 1] - fit.interval[:, 0] < truth)
    assert -1.0 < fit.correlation[0, 1] < 1.0


def test_without_gravity_the_density_is_unidentifiable_and_not_moved(clean_bag):
    """No gravity in the model: the densities enter no load, their direction is null."""
    data = read_yaml(TWO)
    parameters = [resolve_parameter(data, name) for name in (E, RHO, NU)]
    fit = Identification(data, parameters, observations(clean_bag), np.zeros(3),
                         IdentificationOptions(strains=PAPER)).run()
    # The paper's strains have no torsion or shear: the Poisson ratio enters nothing either.
    assert set(fit.unidentifiable) == {RHO, NU}
    assert fit.values[1:] == pytest.approx(fit.start[1:], rel=1e-12)
    assert np.all(np.isnan(fit.interval[1:])) and np.all(np.isinf(fit.std[1:]))
    assert np.isfinite(fit.interval[0]).all() and fit.singular_values[-1] == 0.0


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_table_i_fit_and_the_paper_parameters(capsys, tmp_path):
    fitted = tmp_path / 'fitted.yaml'
    code, out, _ = run_cli(capsys, 'identify', TABLE, '--robot', ONE, '--params', f'{E},{RHO}',
                           '--out', fitted, '--json', '--quiet')
    assert code == 0
    report = json.loads(out)
    measured = read_table(TABLE)
    tips = np.array(report['predicted_tips'])
    gaps = np.array([(t - o.tip)[[0, 2]] for t, o in zip(tips, measured)])
    assert report['tip_rms_m'] == pytest.approx(np.sqrt(np.mean(gaps**2)))
    # The measured column: a stiffer body than Table II's 110 kPa, within a few mm.
    e = report['parameters'][E]
    assert 1.5e5 < e['estimate'] < 3e5 and e['interval_95'][0] < e['estimate']
    assert report['tip_rms_m'] < 4e-3
    # Table II's parameters are ~23 mm rms from the paper's own model column.
    forward = report['forward']
    assert forward['values'][E] == 1.1e5
    assert forward['rms_vs_paper_model_column_mm'] > 10.0
    # The overlay solves to the fit's tips.
    for load, tip in zip((0, 400), tips[[0, 3]]):
        code, out, _ = run_cli(capsys, 'solve', '--robot', fitted, '--strains', 'full', '--json',
                               '--tip-wrench', f'0,0,{-load * GRAM_FORCE},0,0,0')
        assert code == 0
        assert np.allclose(json.loads(out)['tip_position'], tip, atol=1e-9)
    header = fitted.read_text().split('robot:')[0]
    assert f"{E} = {e['estimate']:.6g}" in header and 'correlation' in header
    # The --set arguments give the same description.
    fitted_description = load_description(fitted)
    overlaid = load_description(ONE, report['set'])
    assert (fitted_description.links[0].body.youngs_modulus
            == pytest.approx(overlaid.links[0].body.youngs_modulus, rel=1e-8))


def test_table_i_model_column_fit_is_closer_than_the_paper_parameters(capsys):
    code, out, err = run_cli(capsys, 'identify', TABLE, '--robot', ONE, '--params', f'{E},{RHO}',
                             '--column', 'model', '--strains', 'custom', '--json')
    assert code == 0
    report = json.loads(out)
    assert err.startswith('iteration 1: ') and err.count('\n') == report['iterations']
    assert report['tip_rms_m'] < 3e-3
    assert 1.5e5 < report['parameters'][E]['estimate'] < 2.5e5
    assert 1e3 * report['tip_rms_m'] < report['forward']['rms_vs_paper_model_column_mm'] / 5


def test_the_fitted_two_module_description_runs_the_model_node_core(clean_bag, tmp_path):
    from rdsr_model.cores.model_core import ModelCore
    fitted = tmp_path / 'fitted.yaml'
    code = main(['identify', str(clean_bag), '--params', f'{E},{RHO}', '--strains', 'paper',
                 '--out', str(fitted), '--quiet'])
    assert code == 0
    description = load_description(fitted)
    assert description.links[2].body.density == pytest.approx(TRUTH['density'], rel=1e-6)
    from rosbags.typesys import Stores, get_typestore
    factory = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
    core = ModelCore(factory, lambda topic, msg: None,
                     {'robot_description': str(fitted), 'strains': 'paper'})
    assert core.estimator.model.description.links[0].body.youngs_modulus == pytest.approx(
        TRUTH['youngs_modulus'], rel=1e-6)


def test_bad_parameters_name_the_nearest_key(tmp_path):
    data = read_yaml(TWO)
    with pytest.raises(ConfigError, match=r'nearest known key: robot\.links\.\*\.body\.'
                                          r'youngs_modulus'):
        resolve_parameter(data, 'robot.links.*.body.youngs_modulos')
    with pytest.raises(ConfigError, match='not a material key'):
        resolve_parameter(data, 'robot.links.*.length')
    single = resolve_parameter(data, 'robot.links.module_2.rods.density')
    assert single.keys == ('robot.links.module_2.rods.density',)
    assert len(resolve_parameter(data, RHO).paths) == 2     # the rigid connector has no body


@pytest.mark.parametrize('args, fragment', [
    (['--params', 'robot.links.*.body.densty'], 'nearest known key: robot.links.*.body.density'),
    (['--params', f'{E},{E}'], 'distinct'),
    (['--params', E, '--tip-noise', '0'], 'tip_noise'),
    (['--params', E, '--calibration', 'c.yaml'], '--calibration'),
])
def test_bad_identify_arguments_exit_2_with_one_line(capsys, args, fragment):
    code, _, err = run_cli(capsys, 'identify', TABLE, '--robot', ONE, '--quiet', *args)
    assert code == 2
    assert fragment in err and err.count('\n') == 1


def test_a_bad_table_and_a_bag_without_ground_truth_exit_2(capsys, tmp_path):
    table = tmp_path / 'bad.csv'
    table.write_text('load_gf,X_m,Z_m\n0,162,-29\n100,abc,-63\n')
    code, _, err = run_cli(capsys, 'identify', table, '--robot', ONE, '--params', E)
    assert code == 2 and 'row 2, X_m' in err and err.count('\n') == 1
    table.write_text('load_gf,X_m\n0,162\n')
    code, _, err = run_cli(capsys, 'identify', table, '--robot', ONE, '--params', E)
    assert code == 2 and "missing ['Z_m']" in err
    bag = tmp_path / 'commands_only'
    with bag_writer(bag) as writer:
        f = msgs.MessageFactory.for_typestore(writer.typestore)
        writer.write('rod_lengths', 1, msgs.joint_state(f, 1, ['rod_1'], position=[0.16]))
    code, _, err = run_cli(capsys, 'identify', bag, '--params', E)
    assert code == 2 and "'/tip_wrench'" in err and err.count('\n') == 1


@pytest.mark.parametrize('row, cell', [
    ('0,1e300,-29', 'X_m: 1e+300 mm outside the plausible range [-10000, 10000] mm'),
    ('0,162,-1e5', 'Z_m: -100000 mm outside the plausible range [-10000, 10000] mm'),
    ('1e300,162,-29', f'load_gf: 1e+300 gf outside the plausible range [0, '
                      f'{TABLE_MAX_LOAD_GF:g}] gf'),
])
def test_an_implausible_table_value_is_one_line_naming_the_file_cell_and_range(capsys, tmp_path,
                                                                               row, cell):
    """A tip of 1e300 mm once ended the fit in a traceback (OverflowError: math range error)."""
    table = tmp_path / 'huge.csv'
    table.write_text(f'load_gf,X_m,Z_m\n100,149,-63\n{row}\n')
    code, _, err = run_cli(capsys, 'identify', table, '--robot', ONE, '--params', E, '--quiet')
    assert code == 2
    assert err == f'rdsr_model: error: {table}: row 2, {cell}\n'
