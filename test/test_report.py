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

"""The evaluation report (Figs. 5, 7, 8 and eq. 19) against a hand computation."""

import numpy as np
import pytest

from rdsr_model.cores import messages as msgs
from rdsr_model.maths.units import GRAM_FORCE
from rdsr_model.offline.bag_io import bag_writer
from rdsr_model.offline.report import collect, summarize, write_report


def test_report_numbers_match_a_hand_computation(tmp_path):
    bag = tmp_path / 'tiny'
    names = ['S1', 'S2']
    rods = [f'rod_{i}' for i in range(1, 7)]
    with bag_writer(bag) as out:
        f = msgs.MessageFactory.for_typestore(out.typestore)
        cases = [  # stamp, load gf, tip, truth, predicted, error
            (1, 0.0, [0.3, 0, 0], [0.301, 0, 0], [0.050, 0.052], [0.001, -0.002]),
            (2, 0.0, [0.3, 0, 0], [0.3, 0.004, 0.003], [0.049, 0.051], [0.003, 0.000]),
            (3, 100.0, [0.2, 0, 0.1], [0.2, 0, 0.098], [0.050, 0.050], [-0.001, 0.001]),
            # S2 implausible: the sensor node leaves it out of the error.
            (4, 100.0, [0.2, 0, 0.1], [0.2, 0, 0.098], [0.050, 0.050], [0.003]),
        ]
        for stamp, grams, tip, truth, predicted, error in cases:
            out.write('tip_wrench', stamp, msgs.wrench_stamped(
                f, stamp, 'base_link', [grams * GRAM_FORCE, 0, 0, 0, 0, 0]))
            out.write('rod_lengths', stamp, msgs.joint_state(f, stamp, rods, position=[0.16] * 6))
            g = np.eye(4)
            g[:3, 3] = tip
            out.write('tip_pose', stamp, msgs.pose_stamped(f, stamp, 'base_link', g))
            out.write('tip/ground_truth', stamp, f.new(
                'geometry_msgs/msg/PointStamped', header=msgs.header(f, stamp, 'base_link'),
                point=msgs.point(f, truth)))
            out.write('pss_lengths/predicted', stamp,
                      msgs.joint_state(f, stamp, names, position=predicted))
            out.write('pss_lengths/error', stamp,
                      msgs.joint_state(f, stamp, names[:len(error)], position=error))
    assert collect(bag)['missing'] == [
        'no /session/phase: every command reported, the calibration phase included',
        'no /tip_pose/estimated: no sensed-shape tip errors (no tip-load estimates)']
    summary = summarize(collect(bag), 0.330)
    assert summary['sensed_tip_error'] == {}
    assert summary['tip_error']['0']['n'] == 2
    assert summary['tip_error']['0']['mean_mm'] == pytest.approx((1.0 + 5.0) / 2)
    assert summary['tip_error']['100']['max_mm'] == pytest.approx(2.0)
    assert summary['tip_error']['0']['mean_percent_of_length'] == pytest.approx(3.0 / 330 * 100)
    s0 = summary['sensor_error']['0']
    assert s0['rmse_mm']['S1'] == pytest.approx(np.sqrt((1.0 + 9.0) / 2))
    measured = np.array([0.051, 0.052])         # predicted + error, S1
    rel = np.sqrt(np.mean((np.array([0.001, 0.003]) / measured) ** 2)) * 100
    assert s0['rmse_percent']['S1'] == pytest.approx(rel)
    assert summary['sensor_error']['100']['rmse_mm']['S2'] == pytest.approx(1.0)
    assert summary['sensor_error']['100']['n_per_sensor'] == {'S1': 2, 'S2': 1}
    assert summary['sensor_error']['100']['rmse_mm']['S1'] == pytest.approx(np.sqrt(5.0))
    written = write_report(bag, tmp_path / 'report', 0.330)
    assert written['tip_error'] == summary['tip_error']
    half = summarize(collect(bag), 0.165)['tip_error']['0']['mean_percent_of_length']
    assert half == pytest.approx(2 * summary['tip_error']['0']['mean_percent_of_length'])
    text = (tmp_path / 'report' / 'summary.md').read_text()
    assert '% of 330 mm' in text and 'Sensed-shape' not in text
    assert text.count('no /tip_pose/estimated') == 1
    for name in ('tip_error.png', 'sensor_error.png', 'sensor_rmse.png', 'summary.json',
                 'summary.md'):
        assert (tmp_path / 'report' / name).stat().st_size > 0


def test_sensed_tips_are_compared_with_the_truth_of_the_command_in_force(tmp_path):
    bag = tmp_path / 'sensed'
    rods = [f'rod_{i}' for i in range(1, 7)]
    truths = {10: [0.3, 0, 0], 20: [0.2, 0, 0.1]}
    sensed = {5: [0, 0, 0.1], 12: [0.002, 0, 0], 15: [0, 0.004, 0], 25: [0, 0, 0.001]}
    with bag_writer(bag) as out:
        f = msgs.MessageFactory.for_typestore(out.typestore)
        for stamp in sorted(set(truths) | set(sensed)):
            g = np.eye(4)
            if stamp in truths:
                grams = 0.0 if stamp == 10 else 100.0
                out.write('tip_wrench', stamp, msgs.wrench_stamped(
                    f, stamp, 'base_link', [grams * GRAM_FORCE, 0, 0, 0, 0, 0]))
                out.write('rod_lengths', stamp,
                          msgs.joint_state(f, stamp, rods, position=[0.16] * 6))
                g[:3, 3] = truths[stamp]
                out.write('tip_pose', stamp, msgs.pose_stamped(f, stamp, 'base_link', g))
                out.write('tip/ground_truth', stamp, f.new(
                    'geometry_msgs/msg/PointStamped', header=msgs.header(f, stamp, 'base_link'),
                    point=msgs.point(f, truths[stamp])))
                out.write('pss_lengths/predicted', stamp,
                          msgs.joint_state(f, stamp, ['S1'], position=[0.05]))
            else:       # a measurement's estimate: the truth of the last command before it
                g[:3, 3] = np.add(truths[max([t for t in truths if t < stamp], default=10)],
                                  sensed[stamp])
                out.write('tip_pose/estimated', stamp, msgs.pose_with_covariance_stamped(
                    f, stamp, 'base_link', g, np.eye(6)))
    summary = write_report(bag, tmp_path / 'report', 0.330)
    assert summary['tip_error']['0']['mean_mm'] == summary['tip_error']['100']['mean_mm'] == 0.0
    rows = summary['sensed_tip_error']      # stamp 5, before any command: not compared
    assert rows['0']['n'] == 2 and rows['0']['mean_mm'] == pytest.approx(3.0)
    assert rows['0']['max_mm'] == pytest.approx(4.0)
    assert rows['100']['n'] == 1 and rows['100']['mean_mm'] == pytest.approx(1.0)
    assert not any('tip_pose/estimated' in note for note in summary['missing'])
    assert '## Sensed-shape tip position error' in (tmp_path / 'report' / 'summary.md').read_text()


def test_a_live_camera_s_truths_belong_to_the_command_in_force(tmp_path):
    """Camera stamps of their own (a live recording): each truth joins the command before it."""
    bag = tmp_path / 'live'
    rods = [f'rod_{i}' for i in range(1, 7)]
    commands = {10: ([0.3, 0, 0], 0.0), 20: ([0.2, 0, 0.1], 100.0)}
    truths = {3: [9, 9, 9], 13: [0.301, 0, 0], 17: [0.3, 0.002, 0], 24: [0.2, 0, 0.104]}
    sensed = {16: [0.3, 0.001, 0], 22: [0.2, 0, 0.1]}
    with bag_writer(bag) as out:
        f = msgs.MessageFactory.for_typestore(out.typestore)
        for stamp in sorted(set(commands) | set(truths) | set(sensed)):
            g = np.eye(4)
            if stamp in commands:
                tip, grams = commands[stamp]
                out.write('tip_wrench', stamp, msgs.wrench_stamped(
                    f, stamp, 'base_link', [grams * GRAM_FORCE, 0, 0, 0, 0, 0]))
                out.write('rod_lengths', stamp,
                          msgs.joint_state(f, stamp, rods, position=[0.16] * 6))
                g[:3, 3] = tip
                out.write('tip_pose', stamp, msgs.pose_stamped(f, stamp, 'base_link', g))
                out.write('pss_lengths/predicted', stamp,
                          msgs.joint_state(f, stamp, ['S1'], position=[0.05]))
            if stamp in truths:
                out.write('tip/ground_truth', stamp, f.new(
                    'geometry_msgs/msg/PointStamped', header=msgs.header(f, stamp, 'base_link'),
                    point=msgs.point(f, truths[stamp])))
            if stamp in sensed:
                g[:3, 3] = sensed[stamp]
                out.write('tip_pose/estimated', stamp, msgs.pose_with_covariance_stamped(
                    f, stamp, 'base_link', g, np.eye(6)))
    summary = summarize(collect(bag), 0.330)
    tips = summary['tip_error']     # the truth at 3, before any command, is not compared
    assert tips['0']['n'] == 2 and tips['0']['mean_mm'] == pytest.approx(1.5)
    assert tips['100']['n'] == 1 and tips['100']['max_mm'] == pytest.approx(4.0)
    sensed_rows = summary['sensed_tip_error']   # 16: the truth at 17, nearer than 13's
    assert sensed_rows['0']['n'] == 1 and sensed_rows['0']['mean_mm'] == pytest.approx(1.0)
    assert sensed_rows['100']['mean_mm'] == pytest.approx(4.0)
