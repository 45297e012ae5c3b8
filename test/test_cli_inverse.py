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

"""Command line ``inverse``: answers checked by ``solve``, unreachable targets, bad input."""

import json
import warnings

import numpy as np
import pytest

from support import NON_FINITE_WORD, run_cli

from rdsr_model.cores.parameters import INVERSE_PARAMETERS
from rdsr_model.inverse.statics import unit_quaternion

GRAVITY = '0,0,-9.81'
WRENCH = '0.5,0,-1,0,0,0'
FROM = '0.165,0.155,0.16,0.34,0.32,0.33'


run = run_cli      # in this process (``support.run_cli``)


def solve_tip(lengths, *extra):
    """Return the forward ``solve`` JSON of a command (paper strains, the same scene)."""
    out = run('solve', '--rods', ','.join(f'{v:.17g}' for v in lengths), '--gravity', GRAVITY,
              '--tip-wrench', WRENCH, '--strains', 'paper', '--json', *extra)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_inverse_json_reaches_the_target_by_an_independent_solve():
    out = run('inverse', '--tip', '0.30,0.05,0.02', '--gravity', GRAVITY, '--tip-wrench',
              WRENCH, '--from', FROM, '--strains', 'paper', '--json')
    assert out.returncode == 0, out.stderr
    assert not NON_FINITE_WORD.search(out.stdout)
    report = json.loads(out.stdout)
    assert report['reachable'] and report['converged'] and report['nearest'] is None
    for key in ('rod_lengths', 'tip_position', 'position_error_m', 'rod_forces', 'iterations',
                'solve_time_s', 'startup_s', 'active_limits', 'strains'):
        assert key in report
    assert report['orientation_error_rad'] is None        # no target orientation: null
    assert report['position_error_m'] <= 1e-6
    lengths = list(report['rod_lengths'].values())
    forward = solve_tip(lengths)
    assert np.linalg.norm(np.subtract(forward['tip_position'], [0.30, 0.05, 0.02])) <= 1e-5
    np.testing.assert_allclose(list(forward['rod_forces'].values()),
                               list(report['rod_forces'].values()), atol=1e-6)


def test_inverse_with_an_orientation_reaches_it_by_an_independent_solve():
    pose = solve_tip([0.158, 0.163, 0.161, 0.325, 0.336, 0.331])
    out = run('inverse', '--tip', ','.join(map(repr, pose['tip_position'])), '--orientation',
              ','.join(map(repr, pose['tip_orientation'])), '--gravity', GRAVITY,
              '--tip-wrench', WRENCH, '--strains', 'paper', '--json')
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['orientation_error_rad'] <= 1e-5
    forward = solve_tip(list(report['rod_lengths'].values()))
    assert np.linalg.norm(np.subtract(forward['tip_position'], pose['tip_position'])) <= 1e-5
    # Quaternions q and -q are one orientation: compare |<q1, q2>| with 1.
    dot = abs(np.dot(forward['tip_orientation'], pose['tip_orientation']))
    assert 2.0 * np.arccos(min(dot, 1.0)) <= 1e-5


def test_unreachable_target_exits_1_and_names_the_nearest_point():
    out = run('inverse', '--tip', '1,0,0', '--gravity', GRAVITY)
    assert out.returncode == 1, out.stderr
    assert 'nearest reachable tip' in out.stdout
    out = run('inverse', '--tip', '1,0,0', '--gravity', GRAVITY, '--json')
    assert out.returncode == 1
    report = json.loads(out.stdout)
    assert not report['reachable'] and report['rod_lengths'] is None
    assert report['distance_m'] > 0.5
    # Phase 1 stops at the nearest point within a millionth of its distance (it took all 200
    # iterations to a tenth of a tip tolerance), with that point's verdict.
    assert report['iterations'] < 100 and 'no convergence' not in report['reason']
    forward = run('solve', '--rods', ','.join(
        f'{v:.17g}' for v in report['nearest_rod_lengths'].values()), '--gravity', GRAVITY,
        '--strains', 'medium', '--json')                 # the inverse's default
    tip = json.loads(forward.stdout)['tip_position']
    assert np.linalg.norm(np.subtract(tip, report['nearest'])) <= 1e-5


@pytest.mark.parametrize('args, fragment', [
    (('--tip', '1,0'), '--tip'),
    (('--tip', '0.3,0,0', '--from', '0.1,0.1'), '--from: rod_lengths: expected 6 values'),
    (('--tip', '0.3,0,0', '--from', '9,0.16,0.18,0.31,0.31,0.34'),
     '--from: rod_lengths[rod_1]: 9.0 m outside the accepted range'),
    (('--tip', '0.3,0,0', '--orientation', '0,0,0,2'), 'orientation'),
    (('--tip', '0.3,0,0', '--max-rod-force', '-1'), 'max_rod_force'),
    (('--tip', '0.3,0,0', '--max-length-ratio', '0.9'), 'max_length_ratio'),
    (('--tip', '0.3,0,0', '--tolerance', '1'), '--tolerance'),
    (('--tip', '0.3,0,0', '--tip-wrench', '1,2,3'), '--tip-wrench'),
])
def test_inverse_bad_arguments_give_one_line_and_exit_2(args, fragment):
    out = run('inverse', *args)
    assert out.returncode == 2
    assert fragment in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize('option, value, parameter', [
    ('--max-length-ratio', '1e300', 'max_rod_length_ratio'),    # fuzzing found it accepted
    ('--min-length-ratio', '0.3', 'min_rod_length_ratio'),
    ('--max-rod-force', '2e4', 'max_rod_force'),
    ('--force-weight', '1e7', 'force_weight'),
])
def test_inverse_options_are_held_to_the_inverse_nodes_parameter_ranges(option, value, parameter):
    spec = next(spec for spec in INVERSE_PARAMETERS if spec.name == parameter)
    out = run('inverse', '--tip', '0.3,0,0', option, value)
    assert out.returncode == 2
    assert out.stderr == (f'rdsr_model: error: {option}: {float(value):g}; accepted range '
                          f'[{spec.low:g}, {spec.high:g}]\n')


def test_a_far_from_unit_orientation_is_one_line_naming_the_tolerance():
    """A norm of 1e300 once printed numpy's overflow warnings before the error."""
    out = run('inverse', '--tip', '0.3,0,0', '--orientation', '1e300,0,0,0')
    assert out.returncode == 2
    assert out.stderr == ('rdsr_model: error: --orientation: expected a unit quaternion qx, qy, '
                          'qz, qw (norm within 0.001 of 1), got [1e+300, 0.0, 0.0, 0.0]\n')


def test_the_cli_and_the_inverse_node_share_one_unit_quaternion_rule():
    with warnings.catch_warnings():
        warnings.simplefilter('error')      # no overflow on the way
        np.testing.assert_allclose(unit_quaternion([0, 0, 0, 1 + 0.9e-3]), [0, 0, 0, 1])
        for bad in ([1e300, 0, 0, 0], [1e308, 1e308, 1e308, 0], [0, 0, 0, 1.0011], [0, 0, 1],
                    [0, 0, np.nan, 1]):
            with pytest.raises(ValueError, match=r'^orientation: .*norm within 0\.001 of 1'):
                unit_quaternion(bad)
