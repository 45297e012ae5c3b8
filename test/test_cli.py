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

"""Command line: JSON fields, plot, overrides and one-line errors with exit code 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from support import CONFIG, run_cli

S = '0.150,0.160,0.180,0.310,0.310,0.340'


run = run_cli      # in this process; ``--version`` below runs ``python -m rdsr_model`` itself


def test_solve_json_has_the_documented_fields(tmp_path):
    out = run(
        'solve',
        '--robot',
        str(CONFIG / 'rdsr_two_module.yaml'),
        '--rods',
        S,
        '--tip-wrench',
        '1.96,0,0,0,0,0',
        '--gravity',
        '9.81,0,0',
        '--json',
        '--plot',
        str(tmp_path / 'b.png'),
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    for key in (
        'converged',
        'iterations',
        'residual_norm',
        'solve_time_s',
        'tip_position',
        'rod_forces',
        'sensor_lengths',
        'backbone',
        'q',
        'limit_points',
        'strains',
    ):
        assert key in report
    assert report['converged'] is True
    assert len(report['tip_position']) == 3
    assert sorted(report['rod_forces']) == [f'rod_{i}' for i in range(1, 7)]
    assert list(report['sensor_lengths']) == [f'S{i}' for i in range(1, 19)]
    assert all(len(row) == 7 for row in report['backbone'])
    strains = report['strains']
    assert strains['preset'] == 'auto' and len(report['q']) == strains['dof'] > 18
    assert strains['estimated_tip_error_m'] <= strains['tolerance_m'] == 5e-4
    assert strains['estimated_sensor_error_m'] <= strains['sensor_tolerance_m'] == 1e-4
    assert (tmp_path / 'b.png').stat().st_size > 10000


@pytest.mark.parametrize('preset, dof', [('paper', 18), ('full', 62), ('custom', 18)])
def test_a_fixed_strain_preset(preset, dof):
    out = run('solve', '--rods', S, '--gravity', '9.81,0,0', '--strains', preset, '--json')
    report = json.loads(out.stdout)
    assert report['converged'] and len(report['q']) == report['strains']['dof'] == dof
    assert report['strains']['estimated_tip_error_m'] is None


def test_set_overrides_a_description_key():
    base = json.loads(run('solve', '--rods', S, '--gravity', '0,0,-9.81', '--json').stdout)
    heavy = json.loads(
        run(
            'solve',
            '--rods',
            S,
            '--gravity',
            '0,0,-9.81',
            '--json',
            '--set',
            'robot.links.module_2.body.density=2000',
        ).stdout
    )
    assert heavy['tip_position'][2] < base['tip_position'][2] - 1e-3


@pytest.mark.parametrize(
    'args, fragment',
    [
        (['solve', '--rods', '0.15,0.16'], 'expected 6 values'),
        (['solve', '--rods', S, '--tip-wrench', '1,2'], '--tip-wrench'),
        (['solve', '--rods', 'a,b'], '--rods'),
        (['solve', '--rods', S, '--set', 'robot.links.module_1.body.density=-3'], 'density'),
        (['solve', '--rods', S, '--robot', '/nonexistent.yaml'], 'cannot read'),
        (['solve'], '--rods: required for rdsr_two_module: 6 lengths in m (rod_1,'),
        (['solve', '--robot', str(CONFIG / 'rdsr_one_module.yaml'), '--rods', '0.16'],
         'rdsr_one_module has no actuated rods; omit --rods'),
        (['solve', '--rods', S, '--set', 'robot.links.module_1.body.densty=50000'],
         'robot.links[0].body.densty: unknown key; did you mean robot.links[0].body.density?'),
        (['solve', '--rods', S, '--set', 'robot.links.module_1.body.densty=5'], 'densty'),
        (['solve', '--rods', S, '--set', 'robot.links.module_1.body.density=[1, 2'],
         '--set robot.links.module_1.body.density: invalid YAML at line 1, column'),
        (['solve', '--rods', S, '--plot', '/nonexistent/b.png'], 'does not exist'),
        (['solve', '--rods', S, '--samples', '1'], '--samples: 1; accepted range [2, 1000]'),
        (['solve', '--rods', S, '--samples', '100000'], 'accepted range [2, 1000]'),
        (['solve', '--rods', S, '--tolerance', '1e-300'], '--tolerance'),
        (['solve', '--rods', S, '--strain-tolerance', '0'],
         '--strain-tolerance: 0; accepted range [1e-06, 0.1]'),
        (['solve', '--rods', S, '--strain-sensor-tolerance', 'nan'],
         '--strain-sensor-tolerance: nan'),
        (['solve', '--rods', S, '--strains', 'fast'], "invalid choice: 'fast'"),
        (['replay', 'in', '--out', 'out', '--strain-tolerance', '1'],
         '--strain-tolerance: 1; accepted range'),
        (['simulate-session', '--out', 'out', '--seed', '-1'], '--seed: -1; accepted: 0 or more'),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(args, fragment):
    out = run(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], out.stderr


def test_robot_without_actuated_rods_needs_no_rods():
    out = run('solve', '--robot', str(CONFIG / 'rdsr_one_module.yaml'), '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['converged'] and report['tip_position'][2] < -0.01    # it sags
    empty = run('solve', '--robot', str(CONFIG / 'rdsr_one_module.yaml'), '--rods', '', '--json')
    assert json.loads(empty.stdout)['tip_position'] == report['tip_position']


def strict(text):
    """Parse RFC 8259 JSON: NaN and Infinity are not JSON."""
    def refuse(constant):
        raise ValueError(f'not JSON: {constant}')
    return json.loads(text, parse_constant=refuse)


def test_json_is_strict_also_for_a_failed_solve():
    out = run('solve', '--rods', S, '--tip-wrench', '0,0,-500,0,0,0', '--json')
    assert out.returncode == 1
    report = strict(out.stdout)
    assert report['converged'] is False and report['residual_norm'] is None
    assert strict(run('solve', '--rods', S, '--json').stdout)['converged'] is True


def test_solve_time_excludes_the_start_up():
    report = strict(run('solve', '--rods', S, '--gravity', '9.81,0,0', '--json').stdout)
    assert 0 < report['solve_time_s'] < report['startup_s']


def test_numbers_in_the_usual_forms_and_unknown_keys_in_a_file(tmp_path):
    with_gravity = ('solve', '--rods', S, '--gravity', '0,0,-9.81', '--json', '--set')
    exponent = strict(run(*with_gravity, 'robot.links.module_2.body.density=2e3').stdout)
    plain = strict(run(*with_gravity, 'robot.links.module_2.body.density=2000').stdout)
    assert exponent['tip_position'] == plain['tip_position']
    text = (CONFIG / 'rdsr_two_module.yaml').read_text()
    typo = tmp_path / 'typo.yaml'
    typo.write_text(text.replace('zanna_order: 4}', 'zanna_ordr: 4}', 1))
    out = run('solve', '--rods', S, '--robot', str(typo))
    assert out.returncode == 2 and out.stderr.strip().splitlines() == [
        'rdsr_model: error: robot.links[0].discretization.zanna_ordr: unknown key; did you '
        'mean robot.links[0].discretization.zanna_order?']
    broken = tmp_path / 'broken.yaml'
    broken.write_text(text.replace('length: 0.160', 'length: [0.160', 1))
    out = run('solve', '--rods', S, '--robot', str(broken))
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert f'{broken}: invalid YAML at line' in out.stderr


def test_session_calibrate_replay_report(tmp_path):
    bag, cal, out, report = (tmp_path / n for n in ('session', 'cal.yaml', 'out', 'report'))
    assert run('simulate-session', '--out', str(bag), '--configurations', '1').returncode == 0
    done = run('calibrate', str(bag), '--out', str(cal))
    assert done.returncode == 0, done.stderr
    assert 'R^2' in done.stdout and cal.exists()
    done = run('replay', str(bag), '--out', str(out), '--report', str(report),
               '--calibration', str(cal), '--quiet')
    assert done.returncode == 0, done.stderr
    commands = 31 + 4    # the calibration phase's steps, then one configuration under 4 loads
    assert f'{commands} commands, {commands} solved, 0 inputs rejected' in done.stdout
    assert (report / 'summary.md').exists() and (out / 'metadata.yaml').exists()
    # The session's robot is the full model: its sensors are predicted to the noise, the paper's
    # strains are 0.2 mm off (the stretch gradient), and auto is held to 0.1 mm.
    summary = json.loads((report / 'summary.json').read_text())
    # The estimator ran on the measured lengths: hanging weights are axial, which the sensors
    # barely see; the transverse components are near the noise.
    assert 'tip loads estimated: ' in done.stdout and (report / 'force_error.png').exists()
    assert set(summary['force_error']) == {'0', '100', '200', '300'}
    for row in summary['force_error'].values():
        assert row['n'] > 0 and max(row['rmse_n']['y'], row['rmse_n']['z']) < 0.05
    # The sensed state lands in the bag, one per estimate; its tip is about the model's.
    estimated = int(done.stdout.split('tip loads estimated: ')[1].split()[0])
    for topic in ('backbone/estimated', 'tip_pose/estimated', 'pss_lengths/fitted',
                  'pss_lengths/residual', 'pss_strains/estimated'):
        assert f'/{topic} {estimated},' in done.stdout, topic
    assert set(summary['sensed_tip_error']) == set(summary['tip_error'])
    for load, row in summary['sensed_tip_error'].items():
        assert row['n'] > 0 and row['mean_mm'] < summary['tip_error'][load]['mean_mm'] + 1.0
        assert f"{load:>5} gf: sensed tip error mean {row['mean_mm']:.2f} mm" in done.stdout
    presets = summary['strain_presets']
    assert list(presets) == ['paper', 'full', 'auto']
    for load in ('0', '300'):
        sensor = {name: rows[load]['sensor_rmse_mm'] for name, rows in presets.items()}
        assert sensor['full'] < 0.06 and sensor['auto'] < sensor['full'] + 0.1
        assert sensor['paper'] > 0.15
    again = run('replay', str(bag), '--out', str(out), '--quiet')
    assert again.returncode == 2 and 'refusing to overwrite' in again.stderr
    bad = run('replay', str(bag), '--out', str(tmp_path / 'x'), '--remap', 'nonsense')
    assert bad.returncode == 2 and 'OLD:=NEW' in bad.stderr
    (tmp_path / 'file').write_text('')
    for args in (('replay', str(bag), '--out', str(tmp_path / 'y'), '--report',
                  str(tmp_path / 'file')), ('report', str(out), '--out', str(tmp_path / 'file'))):
        bad = run(*args)
        assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
            f'rdsr_model: error: {args[-2]} {tmp_path / "file"}: exists and is not a folder']
    assert not (tmp_path / 'y').exists()


def measured_sensors(wrench, *extra):
    """Return the full model's sensor lengths under a tip wrench, as --sensors text."""
    out = run('solve', '--rods', S, '--gravity', '9.81,0,0', '--strains', 'full',
              '--tip-wrench', ','.join(map(str, wrench)), '--json', *extra)
    report = json.loads(out.stdout)
    return report['sensor_lengths'], report['rod_forces']


def test_estimate_gives_the_load_back_as_strict_json(tmp_path):
    sensors, forces = measured_sensors([0.5, 1.2, -0.8, 0, 0, 0])
    text = ','.join(f'{k}={v!r}' for k, v in sensors.items())
    out = run('estimate', '--rods', S, '--gravity', '9.81,0,0', '--sensors', text, '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    for key in ('converged', 'wrench', 'std', 'covariance', 'observability', 'iterations',
                'sensor_residual_rms_m', 'solve_time_s', 'tip_position', 'rod_forces',
                'backbone', 'stable'):
        assert key in report
    assert report['converged'] and report['unknowns'] == ['fx', 'fy', 'fz']
    got = [report['wrench'][k] for k in ('fx', 'fy', 'fz', 'mx', 'my', 'mz')]
    assert got == pytest.approx([0.5, 1.2, -0.8, 0, 0, 0], abs=1e-3)
    assert len(report['covariance']) == 6 and report['std']['mx'] == 0.0
    assert report['observability']['weak'] == []
    # The same from a file, with the rod forces, estimating the wrench.
    (tmp_path / 'sensors.yaml').write_text(
        '\n'.join(f'{k}: {v!r}' for k, v in sensors.items()))
    out = run('estimate', '--rods', S, '--gravity', '9.81,0,0', '--sensors-file',
              str(tmp_path / 'sensors.yaml'), '--estimate', 'wrench', '--rod-forces',
              ','.join(repr(forces[f'rod_{i}']) for i in range(1, 7)), '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['unknowns'] == ['fx', 'fy', 'fz', 'mx', 'my', 'mz']
    assert report['wrench']['fy'] == pytest.approx(1.2, abs=1e-3)
    assert report['std']['fx'] > 0 and report['std']['mz'] > 0


@pytest.mark.slow      # two contact estimates of 33 fits each: 12 s
def test_estimate_contact_finds_a_tip_load_at_the_tip():
    """--contact: a load at the tip, placed there (the last candidate), its force given back."""
    sensors, forces = measured_sensors([0.5, 1.2, -0.8, 0, 0, 0])
    text = ','.join(f'{k}={v!r}' for k, v in sensors.items())
    rods = ','.join(repr(forces[f'rod_{i}']) for i in range(1, 7))
    out = run('estimate', '--rods', S, '--gravity', '9.81,0,0', '--sensors', text,
              '--rod-forces', rods, '--contact', '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    contact = report['contact']
    assert report['converged'] and contact['arc_length'] == pytest.approx(0.33, abs=0.005)
    assert contact['force'] == pytest.approx([0.5, 1.2, -0.8], abs=0.02)
    assert len(contact['candidates']) == len(contact['costs']) == 32
    costs = [np.inf if c is None else c for c in contact['costs']]     # None: failed there
    assert np.argmin(costs) == 31 and 'modulus' in report and 'backbone' in report
    text = run('estimate', '--rods', S, '--gravity', '9.81,0,0', '--sensors', text,
               '--rod-forces', rods, '--contact').stdout
    assert 'contact at 330.0 mm along the body' in text, text
    bad = run('estimate', '--rods', S, '--sensors', 'S1=0.05', '--contact', '--tip-frame', 'tip')
    assert bad.returncode == 2 and bad.stderr.strip() == (
        'rdsr_model: error: --contact: a force in base axes; accepted with --estimate force, '
        '--unknowns of fx, fy, fz and --tip-frame base')


def test_estimate_subtracts_the_tare_a_calibration_file_records(tmp_path):
    from rdsr_model.cores.pss_calibration import record_tare
    sensors, _ = measured_sensors([0.0, 0.6, 0.3, 0, 0, 0])
    offsets = {name: 2e-4 * (-1) ** i for i, name in enumerate(sensors)}
    calibration = tmp_path / 'calibration.yaml'
    calibration.write_text((CONFIG / 'pss_calibration.yaml').read_text())
    record_tare(calibration, offsets, [float(v) for v in S.split(',')], 0)
    text = ','.join(f'{k}={v + offsets[k]!r}' for k, v in sensors.items())
    reports = [json.loads(run('estimate', '--rods', S, '--gravity', '9.81,0,0', '--sensors', text,
                              '--strains', 'medium', '--json', *extra).stdout)
               for extra in ((), ('--calibration', str(calibration)))]
    assert [r['tared'] for r in reports] == [False, True]
    assert reports[1]['strains']['set'] == 'tw2 b4 e2 sh2 n4'
    assert [reports[1]['wrench'][k] for k in ('fy', 'fz')] == pytest.approx([0.6, 0.3], abs=0.02)
    assert reports[0]['sensor_residual_rms_m'] > 10 * reports[1]['sensor_residual_rms_m']


@pytest.mark.parametrize('args, fragment', [
    ([], '--sensors, --sensors-file: give exactly one'),
    (['--sensors', 'S1=0.05', '--calibration', '/nonexistent.yaml'],
     'calibration: /nonexistent.yaml: cannot read'),
    (['--sensors', 'S1=0.05,S1=0.05'], '--sensors: expected NAME=number pairs, each name once'),
    (['--sensors', 'S1=nan'], "--sensors: expected NAME=number pairs, each name once, got "
                              "'S1=nan'"),
    (['--sensors', 'S1=0.05'], "--sensors: unknown [], missing ['S2'"),
    (['--sensors', 'S1=0.05', '--unknowns', 'fx,tz'], "unknowns: ['fx', 'tz']; accepted"),
    (['--sensors', 'S1=0.05', '--sensor-noise', '0'], 'sensor_noise: 0.0; accepted range'),
    (['--sensors-file', '/nonexistent.yaml'], 'cannot read'),
    (['--sensors-file', 'S5: 5.0'], '[S5]: 5.0 m outside the plausible range [0.025, 0.1] m '
                                    '(min_length_ratio 0.5, max_length_ratio 2'),
    (['--sensors-file', 'S5: .nan'], ': S5: nan is not a finite length in m'),
    (['--sensors-file', 'S5: abc'], ": S5: 'abc' is not a finite length in m"),
])
def test_estimate_bad_arguments_give_one_line_and_exit_2(args, fragment, tmp_path):
    if args[:1] == ['--sensors-file'] and ': ' in args[1]:    # a file of lengths, one bad
        lengths = {f'S{i}': 0.05 for i in range(1, 19)}
        name, value = args[1].split(': ')
        text = ''.join(f'{k}: {value if k == name else v}\n' for k, v in lengths.items())
        (tmp_path / 'sensors.yaml').write_text(text)
        args = ['--sensors-file', str(tmp_path / 'sensors.yaml')]
    out = run('estimate', '--rods', S, *args)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], out.stderr


def test_negative_values_of_comma_list_options_need_no_equals_sign():
    """-9.81,0,0 after --gravity is its value, as --gravity=-9.81,0,0 is."""
    spaced = run('solve', '--rods', S, '--gravity', '-9.81,0,0', '--tip-wrench', '-1e-1,0,0,0,0,0',
                 '--strains', 'paper', '--json')
    assert spaced.returncode == 0, spaced.stderr
    joined = run('solve', '--rods', S, '--gravity=-9.81,0,0', '--tip-wrench=-1e-1,0,0,0,0,0',
                 '--strains', 'paper', '--json')
    tip = [json.loads(out.stdout)['tip_position'] for out in (spaced, joined)]
    assert tip[0] == tip[1]
    short = run('solve', '--rods', S, '--gravity', '-9.81,0')
    assert short.returncode == 2 and short.stderr.strip() == (
        "rdsr_model solve: error: argument --gravity: expected 3 finite comma-separated "
        "numbers, got '-9.81,0'")


@pytest.mark.parametrize('text, got', [('', 'an empty file'), ('[1, 2]\n', 'a list')])
def test_a_robot_file_that_is_no_mapping_is_named(tmp_path, text, got):
    robot = tmp_path / 'robot.yaml'
    robot.write_text(text)
    out = run('solve', '--robot', str(robot), '--rods', S)
    assert out.returncode == 2 and out.stderr.strip() == (
        f'rdsr_model: error: {robot}: expected a robot description (a mapping with robot: and '
        f'scene:), got {got}')


def test_replay_lists_ten_rejections_and_counts_the_rest(tmp_path):
    from rdsr_model.cores import messages as msgs
    from rdsr_model.offline.bag_io import bag_writer
    recorded = tmp_path / 'bad_commands'
    with bag_writer(recorded) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        for k in range(12):
            bag.write('rod_lengths', k + 1, msgs.joint_state(
                f, k + 1, [f'rod_{i}' for i in range(1, 6)], position=np.full(5, 0.16)))
    out = run('replay', str(recorded), '--out', str(tmp_path / 'out'), '--quiet')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert sum(line.startswith('  rejected: ') for line in lines) == 10
    assert '  ... and 2 more rejected' in lines


def test_solve_makes_the_rods_springs_where_they_are_dependent_or_matter():
    """Four rods at 90 degrees: springs; three per module, loaded: springs where they matter."""
    four = CONFIG.parent / 'examples' / 'four_rod_module.yaml'
    out = run('solve', '--robot', str(four), '--rods', '0.199,0.199,0.199,0.199', '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['effects']['rod_compliance'] and report['condition'] < 1e4
    forces = list(report['rod_forces'].values())
    assert np.allclose(forces, forces[0], rtol=1e-9) and forces[0] > 0
    loaded = ['--rods', S, '--gravity', '9.81,0,0', '--strains', 'medium', '--json']
    auto = json.loads(run('solve', *loaded).stdout)
    effect = auto['effects']['rod_compliance_tip_effect_m']
    assert auto['effects']['rod_compliance'] and 5e-4 < effect < 2e-3
    assert not any(w.startswith('rods:') for w in auto['warnings'])
    inextensible = json.loads(run('solve', *loaded, '--rod-compliance', 'off').stdout)
    assert not inextensible['effects']['rod_compliance']
    assert inextensible['effects']['rod_compliance_tip_effect_m'] == effect
    assert inextensible['warnings'][0].startswith('rods: their stretch (EA) would move the tip')
    springs = json.loads(run('solve', *loaded, '--rod-compliance', 'on').stdout)
    assert springs['effects']['rod_compliance'] and not springs['warnings']
    assert np.allclose(springs['tip_position'], auto['tip_position'], atol=1e-9)
    moved = np.subtract(springs['tip_position'], inextensible['tip_position'])
    assert abs(np.linalg.norm(moved) - effect) < 0.05 * effect     # the estimate, to 5 %
    hanging = json.loads(run('solve', '--rods', '0.16,0.16,0.16,0.33,0.33,0.33', '--json').stdout)
    assert not hanging['effects']['rod_compliance']         # unloaded: nothing to stretch them


def test_identify_reads_the_robot_a_table_names_and_refuses_one_with_actuated_rods(tmp_path):
    table = CONFIG.parent / 'data' / 'table_i.csv'
    fit = ['identify', str(table), '--params', 'robot.links.*.body.youngs_modulus', '--quiet']
    out = run(*fit)
    assert out.returncode == 0, out.stderr                 # the one-module rig, as it names
    refused = run(*fit, '--robot', str(CONFIG / 'rdsr_two_module.yaml'))
    assert refused.returncode == 2 and 'Traceback' not in refused.stderr
    assert ('a table of tip positions under loads has no rod commands' in refused.stderr
            and 'rdsr_two_module has 6 actuated rods' in refused.stderr)
    unnamed = tmp_path / 'table.csv'
    unnamed.write_text('\n'.join(line for line in table.read_text().splitlines()
                                 if not line.startswith('# robot:')))
    assert 'rdsr_two_module has 6 actuated rods' in run(
        'identify', str(unnamed), '--params', 'robot.links.*.body.youngs_modulus').stderr


@pytest.mark.parametrize('what', ['robot-description', 'ros-interface'])
def test_reference_prints_and_writes_what_the_docs_hold(tmp_path, what):
    """Each reference printed, written, and the same as the doc/reference/ page made from it."""
    from rdsr_model.offline.reference import REFERENCES
    text = REFERENCES[what]()
    printed = run('reference', what)
    assert printed.returncode == 0 and printed.stdout == text
    written = run('reference', what, '--out', str(tmp_path / 'reference.md'))
    assert written.returncode == 0 and (tmp_path / 'reference.md').read_text() == text
    assert (CONFIG.parent / 'doc' / 'reference' / f'{what}.md').read_text() == text


def test_the_version_is_package_xmls_everywhere():
    """--version, rdsr_model.__version__ and setup.py all take package.xml's."""
    import ast
    from xml.etree import ElementTree

    import rdsr_model

    root = CONFIG.parent
    version = ElementTree.parse(root / 'package.xml').getroot().findtext('version').strip()
    run = subprocess.run([sys.executable, '-m', 'rdsr_model', '--version'], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.strip() == f'rdsr_model {version}', run
    assert rdsr_model.__version__ == version
    setup = next(n for n in ast.walk(ast.parse((root / 'setup.py').read_text()))
                 if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'setup')
    given = next(k.value for k in setup.keywords if k.arg == 'version')
    assert not isinstance(given, ast.Constant)      # read from package.xml, not written twice
