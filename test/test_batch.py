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

"""Batch runs on a 2-worker LocalCluster (127.0.0.1): equal to serial runs, resume, failures."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from support import CONFIG
from rdsr_model.batch.plan import PlanError, load_plan
from rdsr_model.cli import main, run_batch, run_command
from rdsr_model.offline.bag_io import BagReader

pytest.importorskip('distributed')     # the batch extra: scripts/setup_venv.sh installs it

SESSIONS = {'kind': 'session', 'product': {'seed': [0, 1]}, 'configurations': 1,
            'no_estimator': True, 'strains': 'paper', 'calibrate': True,
            'identify': 'robot.links.*.body.youngs_modulus'}
MISSING = {'kind': 'replay', 'name': 'missing', 'bag': 'no_such_bag'}


def write_plan(folder: Path, jobs: list, **top) -> Path:
    path = folder / 'plan.yaml'
    path.write_text(yaml.safe_dump(dict(top, jobs=jobs)))
    return path


@pytest.fixture(scope='module')
def batch(tmp_path_factory):
    """Run a plan of two simulated sessions and one missing bag on 2 workers."""
    folder = tmp_path_factory.mktemp('batch')
    plan = write_plan(folder, [SESSIONS, MISSING])
    status = main(['batch', str(plan), '--out', str(folder / 'out'), '--workers', '2',
                   '--quiet'])
    return folder, plan, status


def record(out: Path, job: str, where: str = 'jobs') -> dict:
    return json.loads((out / where / job / 'job.json').read_text())


def test_a_plan_multiplies_out_its_products_and_globs(tmp_path):
    for name in ('a.mcap', 'b.mcap'):
        (tmp_path / name).write_text('')
    plan = load_plan(write_plan(tmp_path, [
        {'kind': 'replay', 'bag': {'glob': '*.mcap'}, 'product': {'strains': ['paper', 'full']}},
        {'kind': 'identify', 'data': 'a.mcap', 'keys': 'robot.links.*.body.density'}]))
    ids = [job['id'] for job in plan['jobs']]
    assert ids == ['replay-bag=a.mcap-strains=paper', 'replay-bag=a.mcap-strains=full',
                   'replay-bag=b.mcap-strains=paper', 'replay-bag=b.mcap-strains=full',
                   'identify']
    assert plan['jobs'][1]['steps'] == [[
        'replay', str(tmp_path / 'a.mcap'), '--out', '{job}/replayed', '--quiet',
        '--report', '{job}/report', '--strains', 'full']]


@pytest.mark.parametrize('jobs, message', [
    ([{'kind': 'study'}], "jobs[0]: kind: 'study'; accepted replay, session, identify, solve"),
    ([{'kind': 'session', 'seed': 'x'}], "jobs[0]: seed: 'x'; expected an integer"),
    ([{'kind': 'session', 'colour': 1}], "unknown key 'colour' for kind session"),
    ([{'kind': 'replay'}], 'jobs[0]: bag: required'),
    ([{'kind': 'replay', 'bag': {'glob': 'none*'}}], "glob 'none*': matches nothing"),
    ([{'kind': 'session'}, {'kind': 'session'}], 'give the entries distinct names'),
])
def test_a_bad_plan_is_one_line_naming_the_field(tmp_path, capsys, jobs, message):
    plan = write_plan(tmp_path, jobs)
    with pytest.raises(PlanError, match='.*'):
        load_plan(plan)
    assert main(['batch', str(plan), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count('\n') == 1, err


@pytest.mark.slow
def test_a_failing_job_is_recorded_and_the_others_go_on(batch):
    folder, _, status = batch
    out = folder / 'out'
    assert status == 1
    failed = record(out, 'missing', 'failed')
    assert failed['status'] == 'failed'
    assert 'no_such_bag' in failed['reason'] and 'no such bag' in failed['reason']
    assert not (out / 'jobs' / 'missing').exists()
    summary = json.loads((out / 'summary.json').read_text())
    assert (summary['jobs'], summary['ok'], summary['failed']) == (3, 2, 1)
    for seed in (0, 1):
        assert record(out, f'session-seed={seed}')['status'] == 'ok'
    assert list((out / '.scratch').iterdir()) == []


@pytest.mark.slow
def test_jobs_equal_the_same_commands_run_one_by_one(batch, tmp_path, capsys):
    folder, _, _ = batch
    job = folder / 'out' / 'jobs' / 'session-seed=1'
    bag, cal = str(tmp_path / 'session'), str(tmp_path / 'cal.yaml')
    capsys.readouterr()
    assert main(['simulate-session', '--out', bag, '--configurations', '1', '--seed', '1']) == 0
    assert main(['calibrate', bag, '--out', cal]) == 0
    assert main(['replay', bag, '--out', str(tmp_path / 'replayed'), '--quiet', '--report',
                 str(tmp_path / 'report'), '--calibration', cal, '--strains', 'paper',
                 '--no-estimator']) == 0
    capsys.readouterr()
    assert main(['identify', bag, '--params', 'robot.links.*.body.youngs_modulus', '--json',
                 '--quiet', '--calibration', cal]) == 0
    serial = json.loads(capsys.readouterr().out)
    batched = json.loads((job / '3-identify.out').read_text())
    for report in (serial, batched):
        del report['time_s']
    assert batched == serial
    assert (job / 'calibration.yaml').read_text() == Path(cal).read_text()
    assert (json.loads((job / 'report' / 'summary.json').read_text())
            == json.loads((tmp_path / 'report' / 'summary.json').read_text()))
    assert (job / 'session' / 'session.mcap').read_bytes() == (
        tmp_path / 'session' / 'session.mcap').read_bytes()
    batched, serial = (messages(folder / 'replayed') for folder in (job, tmp_path))
    assert len(batched) == len(serial) > 1000
    assert [m[:2] for m in batched] == [m[:2] for m in serial]
    assert [m for m in batched if m[0] != '/diagnostics'] == [   # these carry solve times
        m for m in serial if m[0] != '/diagnostics']


def messages(bag: Path) -> list[tuple]:
    with BagReader(bag) as reader:
        return [(m.topic, m.timestamp, bytes(m.rawdata)) for m in reader.messages()]


@pytest.mark.slow
def test_the_summary_covers_every_job(batch):
    folder, _, _ = batch
    out = folder / 'out'
    summary = json.loads((out / 'summary.json').read_text())
    reports = [json.loads((out / 'jobs' / f'session-seed={s}' / 'report' / 'summary.json')
                          .read_text()) for s in (0, 1)]
    assert set(summary['per_load']) == {'0', '100', '200', '300'}
    for load, row in summary['per_load'].items():
        means = [r['tip_error'][load]['mean_mm'] for r in reports]
        assert row['jobs'] == 2
        assert row['tip_mean_mm'] == pytest.approx(sum(means) / 2, rel=1e-12)
        assert row['tip_worst_job_mean_mm'] == max(means)
    for s, entry in zip((0, 1), summary['records'][:2]):
        fit = json.loads((out / 'jobs' / f'session-seed={s}' / '3-identify.out').read_text())
        row = fit['parameters']['robot.links.*.body.youngs_modulus']
        got = entry['identify']['parameters']['robot.links.*.body.youngs_modulus']
        assert got['estimate'] == row['estimate'] and got['interval_95'] == row['interval_95']
    text = (out / 'summary.md').read_text()
    assert 'session-seed=0' in text and 'no such bag' in text and '95 %' in text
    assert (out / 'summary.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.slow
def test_a_rerun_skips_complete_jobs(batch):
    folder, plan, _ = batch
    out = folder / 'out'
    marks = {s: (out / 'jobs' / f'session-seed={s}' / 'job.json').stat().st_mtime_ns
             for s in (0, 1)}
    summary = run_batch(plan, out, workers=1, progress=False)
    assert (summary['skipped'], summary['failed']) == (2, 1)
    assert {s: (out / 'jobs' / f'session-seed={s}' / 'job.json').stat().st_mtime_ns
            for s in (0, 1)} == marks
    assert record(out, 'missing', 'failed')['steps'][0]['exit'] == 2     # run again


@pytest.mark.slow
def test_a_killed_run_resumes(tmp_path):
    quick = {'kind': 'session', 'name': 'quick', 'configurations': 1, 'no_estimator': True,
             'report': False}
    slow = dict(quick, name='slow', report=True, strains='paper')
    plan = write_plan(tmp_path, [quick, slow])
    out = tmp_path / 'out'
    child = subprocess.Popen([sys.executable, '-m', 'rdsr_model', 'batch', str(plan), '--out',
                              str(out), '--workers', '1', '--quiet'],
                             start_new_session=True, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not (out / 'jobs' / 'quick' / 'job.json').exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(child.pid, signal.SIGKILL)        # the batch and its workers
    child.wait()
    assert (out / 'jobs' / 'quick' / 'job.json').exists()
    assert not (out / 'jobs' / 'slow').exists()
    left = list((out / '.scratch').iterdir())
    mark = (out / 'jobs' / 'quick' / 'job.json').stat().st_mtime_ns
    summary = run_batch(plan, out, workers=1, progress=False)
    assert (summary['ok'], summary['skipped']) == (2, 1)
    assert (out / 'jobs' / 'quick' / 'job.json').stat().st_mtime_ns == mark
    assert record(out, 'slow')['tip_error']
    assert list((out / '.scratch').iterdir()) == [], left


@pytest.mark.slow
def test_a_lost_worker_is_retried_a_bounded_number_of_times(tmp_path):
    plan = write_plan(tmp_path, [{'kind': 'session', 'name': name}
                                 for name in ('steady', 'once', 'doomed')], retries=1)
    attempts = tmp_path / 'attempts'
    attempts.mkdir()

    def execute(job, out):      # sent by value: a stand-in for a job whose worker dies
        mark = attempts / f"{job['id']}-{len(list(attempts.glob(job['id'] + '-*')))}"
        mark.write_text('')
        if job['id'] != 'steady':
            time.sleep(0.5)     # the driver has taken steady's result: it is not recomputed
        if job['id'] == 'doomed' or (job['id'] == 'once' and mark.name.endswith('-0')):
            os._exit(1)
        return {'id': job['id'], 'kind': job['kind'], 'status': 'ok', 'reason': '',
                'steps': [], 'seconds': 0.0}

    # One worker: Dask counts a loss against every task the dying worker holds, and on two
    # a job moved to the other, busy, worker would be counted when that one dies as well.
    summary = run_batch(plan, tmp_path / 'out', workers=1, progress=False, execute=execute)
    status = {r['id']: r['status'] for r in summary['records']}
    assert status == {'steady': 'ok', 'once': 'ok', 'doomed': 'failed'}
    counts = {name: len(list(attempts.glob(name + '-*'))) for name in status}
    assert counts == {'steady': 1, 'once': 2, 'doomed': 2}
    reason = summary['records'][2]['reason']
    assert 'worker died 2 times (retries 1)' in reason


def test_an_unreachable_scheduler_is_one_line_naming_it(tmp_path, capsys):
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]          # closed again: nothing listens there
    plan = write_plan(tmp_path, [{'kind': 'session'}])
    address = f'tcp://127.0.0.1:{port}'
    status = main(['batch', str(plan), '--out', str(tmp_path / 'out'), '--scheduler', address,
                   '--connect-timeout', '1'])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith(f'rdsr_model: error: --scheduler {address}: cannot reach') and (
        err.count('\n') == 1), err


def test_solve_jobs_are_study_cases_equal_to_single_solves(tmp_path, capsys):
    """A product over strain fields and loads: one solve a job, as `solve --json` gives it."""
    rods, gravity = '0.150,0.160,0.180,0.310,0.310,0.340', '9.81,0,0'
    loads = ['0,0,1.96,0,0,0', '0,0,0,0,0,0']
    plan = write_plan(tmp_path, [{'kind': 'solve', 'rods': rods, 'gravity': gravity,
                                  'product': {'strains': ['paper', 'medium'],
                                              'tip_wrench': loads}}])
    out = tmp_path / 'out'
    assert main(['batch', str(plan), '--out', str(out), '--workers', '1', '--quiet']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert (summary['jobs'], summary['ok']) == (4, 4)
    capsys.readouterr()
    for row in summary['records']:
        fields = record(out, row['id'])['fields']
        assert main(['solve', '--rods', rods, '--gravity', gravity, '--strains',
                     fields['strains'], '--tip-wrench', fields['tip_wrench'], '--json']) == 0
        single = json.loads(capsys.readouterr().out)
        batched = row['solve']
        assert batched['strains'] == single['strains']['set'] and batched['stable']
        assert batched['tip_position'] == pytest.approx(single['tip_position'], abs=1e-12)
    assert '## Solves (study cases)' in (out / 'summary.md').read_text()


REFUSED = "argument --rods: expected finite comma-separated numbers, got 'nan,1,1,1,1,1'"


def test_the_command_runner_returns_argparse_exits_instead_of_raising(capsys):
    assert run_command(['solve', '--rods', 'nan,1,1,1,1,1']) == 2
    assert capsys.readouterr().err == f'rdsr_model solve: error: {REFUSED}\n'
    assert run_command(['solve', '--help']) == 0
    assert capsys.readouterr().out.startswith('usage: rdsr_model solve')


def test_a_job_the_cli_refuses_fails_alone_and_its_worker_lives(tmp_path):
    """Argparse's exit in a job (SystemExit, no Exception) once killed every worker it met."""
    rods = '0.150,0.160,0.180,0.310,0.310,0.340'
    plan = write_plan(tmp_path, [{'kind': 'solve', 'name': 'refused', 'rods': 'nan,1,1,1,1,1'},
                                 {'kind': 'solve', 'name': 'fine', 'rods': rods,
                                  'strains': 'paper'}], retries=0)
    out = tmp_path / 'out'
    assert main(['batch', str(plan), '--out', str(out), '--workers', '1', '--quiet']) == 1
    summary = json.loads((out / 'summary.json').read_text())
    statuses = [(r['id'], r['status']) for r in summary['records']]
    assert statuses == [('refused', 'failed'), ('fine', 'ok')]
    reason = f'solve exited 2: rdsr_model solve: error: {REFUSED}'
    assert summary['records'][0]['reason'] == reason
    failed = record(out, 'refused', 'failed')       # written by the job on its worker
    assert failed['reason'] == reason and failed['steps'][0]['exit'] == 2
    assert record(out, 'fine')['solve']['stable']


@pytest.mark.parametrize('top, job, field', [
    ({'params': 'no_params.yaml'}, {'kind': 'solve'}, 'params: {}/no_params.yaml'),
    ({'robot': 'no_robot.yaml'}, {'kind': 'solve'}, 'robot: {}/no_robot.yaml'),
    ({}, {'kind': 'identify', 'data': 'no_table.csv', 'keys': 'robot.links.*.body.density'},
     'jobs[0]: data: {}/no_table.csv'),
    ({}, {'kind': 'solve', 'robot': 'no_robot.yaml'}, 'jobs[0]: robot: {}/no_robot.yaml'),
    ({}, {'kind': 'replay', 'bag': 'no_bag', 'calibration': 'no_cal.yaml'},
     'jobs[0]: calibration: {}/no_cal.yaml'),
    ({}, {'kind': 'session', 'product': {'calibration': ['cal.yaml', 'no_cal.yaml']}},
     'jobs[0]: calibration: {}/no_cal.yaml'),
])
def test_a_plan_naming_a_missing_input_is_refused_before_anything_runs(
        tmp_path, capsys, top, job, field):
    """A missing params or robot file once ran as if none were given."""
    (tmp_path / 'cal.yaml').write_text('')
    plan = write_plan(tmp_path, [job], **top)
    message = f'{plan}: {field.format(tmp_path)}: no such file or folder'
    with pytest.raises(PlanError) as refused:
        load_plan(plan)
    assert str(refused.value) == message
    out = tmp_path / 'out'
    assert main(['batch', str(plan), '--out', str(out)]) == 2
    assert capsys.readouterr().err == f'rdsr_model: error: {message}\n'
    assert not out.exists()


def test_what_a_job_writes_itself_or_a_replay_reads_is_not_required_beforehand(tmp_path):
    plan = load_plan(write_plan(tmp_path, [SESSIONS, MISSING]))
    assert [job['id'] for job in plan['jobs']] == ['session-seed=0', 'session-seed=1', 'missing']


def test_a_job_may_name_its_own_robot(tmp_path):
    """A job's robot replaces the plan's for that job alone (solve and identify)."""
    one = str(CONFIG / 'rdsr_one_module.yaml')
    plan = load_plan(write_plan(tmp_path, [
        {'kind': 'solve', 'name': 'own', 'robot': one},
        {'kind': 'solve', 'name': 'shared'},
        {'kind': 'identify', 'data': str(CONFIG.parent / 'data' / 'table_i.csv'),
         'keys': 'robot.links.*.body.youngs_modulus', 'robot': one}],
        robot=str(CONFIG / 'rdsr_two_module.yaml')))
    robots = [step[step.index('--robot') + 1] for job in plan['jobs'] for step in job['steps']]
    assert robots == [one, str(CONFIG / 'rdsr_two_module.yaml'), one]
