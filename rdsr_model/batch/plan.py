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
A batch plan: YAML read into jobs, each a chain of single-run CLI commands.

Every job is expanded here into the exact ``python -m rdsr_model ...`` argument lists a user
would type, so a batch job gives what running those commands one by one gives. ``{job}`` in
an argument stands for the job's folder; the worker puts its scratch folder there. A plan that
names a missing input (``robot``, ``params``, a job's ``calibration`` or ``data``) is refused
before any job runs. No module here imports the engine.
"""

from __future__ import annotations

import itertools
import re
from glob import glob
from pathlib import Path

from ..gvs.yaml_config import read_yaml

KINDS = ('replay', 'session', 'identify', 'solve')
PLAN_KEYS = ('robot', 'params', 'retries', 'jobs')
COMMON = {'kind': str, 'name': str, 'product': dict}
BOOL, INT, FLOAT, TEXT, TEXTS = bool, int, float, str, list
REPLAY = {'strains': TEXT, 'calibration': TEXT, 'no_estimator': BOOL, 'skip_corrupt': BOOL,
          'remap': TEXTS, 'ignore': TEXTS, 'distro': TEXT, 'storage': TEXT, 'report': BOOL}
FIELDS = {
    'replay': dict(REPLAY, bag=TEXT),
    'session': dict(REPLAY, configurations=INT, seed=INT, calibrate=BOOL, identify=TEXT),
    'identify': {'data': TEXT, 'keys': TEXT, 'robot': TEXT, 'set': TEXTS, 'strains': TEXT,
                 'calibration': TEXT, 'column': TEXT, 'tip_noise': FLOAT,
                 'sensor_noise': FLOAT, 'noise_known': BOOL, 'distro': TEXT},
    'solve': {'robot': TEXT, 'rods': TEXT, 'tip_wrench': TEXT, 'tip_frame': TEXT,
              'gravity': TEXT,
              'strains': TEXT, 'strain_tolerance': FLOAT, 'strain_sensor_tolerance': FLOAT,
              'set': TEXTS, 'tolerance': FLOAT},
}
REQUIRED = {'replay': ('bag',), 'session': (), 'identify': ('data', 'keys'), 'solve': ()}
PATHS = {'bag', 'calibration', 'data', 'robot'}   # a job's robot: the plan's, for it alone
# Paths a job reads that must be there before it runs: a plan naming a missing one is refused.
# Not a replay's bag: that job fails alone, with the replay's reason; nor what a job writes
# itself (a session's calibration), which is no field.
INPUTS = {'calibration', 'data', 'robot'}
DEFAULT_RETRIES = 2


class PlanError(ValueError):
    """A plan that cannot be run: the message names the field and what it accepts."""


def load_plan(path: str | Path) -> dict:
    """Return the plan at ``path`` as {'retries': n, 'jobs': [job, ...]}; PlanError if bad."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get('jobs'), list) or not data['jobs']:
        raise PlanError(f'{path}: jobs: expected a non-empty list of jobs')
    unknown = sorted(set(data) - set(PLAN_KEYS))
    if unknown:
        raise PlanError(f'{path}: unknown key {unknown[0]!r}; accepted {", ".join(PLAN_KEYS)}')
    base = path.resolve().parent
    shared = {}
    for key in ('robot', 'params'):
        if data.get(key) is not None:
            shared[key] = _existing(f'{path}: {key}',
                                    _path(base, _typed(f'{path}: {key}', data[key], TEXT)))
    retries = data.get('retries', DEFAULT_RETRIES)
    if not isinstance(retries, int) or isinstance(retries, bool) or not 0 <= retries <= 10:
        raise PlanError(f'{path}: retries: {retries!r}; accepted an integer in [0, 10]')
    jobs, seen = [], {}
    for k, entry in enumerate(data['jobs']):
        where = f'{path}: jobs[{k}]'
        for job in expand(entry, base, where):
            job['steps'] = steps(job['kind'], job['fields'], shared)
            if job['id'] in seen:
                raise PlanError(f'{where}: job {job["id"]!r} is also made by {seen[job["id"]]}; '
                                'give the entries distinct names')
            seen[job['id']] = where
            jobs.append(job)
    return {'retries': retries, 'jobs': jobs}


def expand(entry, base: Path, where: str) -> list[dict]:
    """Return the jobs of one plan entry: its globs and its ``product`` lists multiplied out."""
    if not isinstance(entry, dict):
        raise PlanError(f'{where}: expected a mapping with a kind')
    kind = entry.get('kind')
    if kind not in KINDS:
        raise PlanError(f'{where}: kind: {kind!r}; accepted {", ".join(KINDS)}')
    fields = FIELDS[kind]
    product = entry.get('product') or {}
    if not isinstance(product, dict):
        raise PlanError(f'{where}: product: expected a mapping key: [values]')
    for key in list(entry) + list(product):
        if key not in fields and (key not in COMMON or key in product):
            raise PlanError(f'{where}: unknown key {key!r} for kind {kind}; accepted '
                            + ', '.join(sorted(fields)))
    axes, fixed = {}, {}
    for key, value in entry.items():
        if key in COMMON:
            continue
        if key in product:
            raise PlanError(f'{where}: {key}: given both alone and in product')
        if isinstance(value, dict) and set(value) == {'glob'}:
            axes[key] = _glob(base, value['glob'], f'{where}: {key}')
        else:
            fixed[key] = value
    for key, values in product.items():
        if not isinstance(values, list) or not values:
            raise PlanError(f'{where}: product.{key}: expected a non-empty list')
        axes[key] = values
    missing = [key for key in REQUIRED[kind] if key not in fixed and key not in axes]
    if missing:
        raise PlanError(f'{where}: {missing[0]}: required for kind {kind}')
    name = _typed(f'{where}: name', entry.get('name', kind), TEXT)
    jobs = []
    for combination in itertools.product(*axes.values()):
        chosen = dict(zip(axes, combination))
        values = dict(fixed, **chosen)
        for key, value in values.items():
            value = _typed(f'{where}: {key}', value, fields[key])
            values[key] = _path(base, value) if key in PATHS else value
            if key in INPUTS:
                _existing(f'{where}: {key}', values[key])
        label = '-'.join([name] + [f'{key}={_label(value)}' for key, value in chosen.items()])
        jobs.append({'id': re.sub(r'[^A-Za-z0-9._=-]+', '_', label), 'kind': kind,
                     'fields': values})
    return jobs


def steps(kind: str, fields: dict, shared: dict) -> list[list[str]]:
    """Return the CLI argument lists of one job, in order; ``{job}`` is its folder."""
    params = ['--params', shared['params']] if 'params' in shared else []
    if 'robot' in fields:
        shared = dict(shared, robot=fields['robot'])
    if kind == 'solve':         # a study case: one scene on one strain field
        argv = ['solve', '--json'] + (['--robot', shared['robot']] if 'robot' in shared else [])
        for item in fields.get('set', []):
            argv += ['--set', item]
        return [argv + _options(fields, ('rods', 'tip_wrench', 'tip_frame', 'gravity', 'strains',
                                         'strain_tolerance', 'strain_sensor_tolerance',
                                         'tolerance'))]
    if kind == 'identify':
        argv = ['identify', fields['data'], '--params', fields['keys'], '--json', '--quiet',
                '--out', '{job}/fitted.yaml'] + _shared(shared)
        for item in fields.get('set', []):
            argv += ['--set', item]
        return [argv + _options(fields, ('strains', 'calibration', 'column', 'tip_noise',
                                         'sensor_noise', 'noise_known', 'distro'))]
    chain, bag, calibration = [], fields.get('bag'), fields.get('calibration')
    common = _options(fields, ('distro', 'storage'))
    if kind == 'session':
        bag = '{job}/session'
        chain.append(['simulate-session', '--out', bag] + common
                     + _options(fields, ('configurations', 'seed')))
        if fields.get('calibrate', False):
            calibration = '{job}/calibration.yaml'
            chain.append(['calibrate', bag, '--out', calibration] + params
                         + _options(fields, ('distro',)))
    replay = ['replay', bag, '--out', '{job}/replayed', '--quiet'] + params + common
    if fields.get('report', True):
        replay += ['--report', '{job}/report']
    if calibration:
        replay += ['--calibration', calibration]
    for key, option in (('remap', '--remap'), ('ignore', '--ignore')):
        for item in fields.get(key, []):
            replay += [option, item]
    chain.append(replay + _options(fields, ('strains', 'no_estimator', 'skip_corrupt')))
    if kind == 'session' and fields.get('identify'):
        identify = ['identify', bag, '--params', fields['identify'], '--json', '--quiet']
        if calibration:
            identify += ['--calibration', calibration]
        chain.append(identify + _shared(shared))
    return chain


def _shared(shared: dict) -> list[str]:
    """Return identify's options for the plan's robot description and ROS parameters."""
    return ((['--robot', shared['robot']] if 'robot' in shared else [])
            + (['--ros-params', shared['params']] if 'params' in shared else []))


def _options(fields: dict, names: tuple[str, ...]) -> list[str]:
    """Return ``--name value`` for the given fields present, ``--name`` for a true flag."""
    out = []
    for name in names:
        if name not in fields:
            continue
        option, value = '--' + name.replace('_', '-'), fields[name]
        if isinstance(value, bool):
            out += [option] if value else []
        else:
            out += [option, str(value)]
    return out


def _typed(where: str, value, kind):
    """Return ``value`` if it is of ``kind`` (int accepted as float); PlanError names it."""
    if kind is FLOAT and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind is TEXTS and isinstance(value, list) and all(isinstance(v, str) for v in value):
        return value
    if kind is not TEXTS and isinstance(value, kind) and (
            kind is BOOL or not isinstance(value, bool)):
        return value
    what = {BOOL: 'true or false', INT: 'an integer', FLOAT: 'a number', TEXT: 'a string',
            TEXTS: 'a list of strings'}[kind]
    raise PlanError(f'{where}: {value!r}; expected {what}')


def _path(base: Path, value: str) -> str:
    """Return a plan path made absolute against the plan's folder (workers read it there)."""
    return str(base / Path(value).expanduser())


def _existing(where: str, path: str) -> str:
    """Return ``path`` if it exists; PlanError names the key and the path if not."""
    if not Path(path).exists():
        raise PlanError(f'{where}: {path}: no such file or folder')
    return path


def _glob(base: Path, pattern, where: str) -> list[str]:
    """Return the sorted matches of a glob pattern relative to the plan's folder."""
    if not isinstance(pattern, str):
        raise PlanError(f'{where}: glob: expected a pattern string')
    found = sorted(glob(str(base / pattern)))
    if not found:
        raise PlanError(f'{where}: glob {pattern!r}: matches nothing under {base}')
    return [str(Path(p).resolve()) for p in found]


def _label(value) -> str:
    """Return a short name of a parameter value for the job's id: a path's file name."""
    text = str(value)
    return Path(text.rstrip('/')).name if '/' in text else text
