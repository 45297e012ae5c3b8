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
Batch runs on Dask: many sessions, sweeps and fits, from a laptop to a cluster.

``python -m rdsr_model batch PLAN.yaml --out DIR [--scheduler ADDRESS] [--workers N]``

The batch layer only schedules: every job runs the same CLI commands a user would run one by
one (``replay``, ``simulate-session``, ``calibrate``, ``identify``, ``solve``), in a worker, so its
results are those commands' results. It imports no CLI: the batch command hands it the command
runner (``rdsr_model.cli.run_command``, ``run.run_batch(..., command=...)``); from Python,
``rdsr_model.run_batch`` and ``rdsr_model.run_job`` run a plan or a job with the CLI's
commands. Needs the optional extra ``pip install '.[batch]'``.

A plan (YAML; relative paths are against the plan's folder)::

    robot: my_robot.yaml          # optional: robot description for identify (--robot)
    params: my_params.yaml        # optional: ROS parameter YAML (--params, --ros-params)
    retries: 2                    # a job whose worker dies is run again this many times
    jobs:
      - kind: replay              # replay (with report) of recorded bags
        bag: {glob: 'bags/*'}     # a glob: one job per match
        strains: paper            # replay options: strains, calibration, no_estimator,
                                  # skip_corrupt, remap, ignore, distro, storage, report
      - kind: session             # simulate a session, [calibrate], replay, report, [identify]
        name: noise
        product: {seed: [0, 1, 2], configurations: [5, 10]}   # Cartesian product: 6 jobs
        calibrate: true
        identify: robot.links.*.body.youngs_modulus
      - kind: solve               # a study case: one scene on one strain field
        product: {strains: [paper, medium, full], tip_wrench: ['0,0,1.96,0,0,0', '0,0,0,0,0,0']}
        rods: 0.150,0.160,0.180,0.310,0.310,0.340
        gravity: 9.81,0,0          # also: tip_frame, set, strain_tolerance, tolerance, ...
      - kind: identify            # fit description keys to a bag or a table
        data: {glob: 'bags/*'}
        keys: robot.links.*.body.youngs_modulus,robot.links.*.body.density
        # also: set, strains, calibration, column, tip_noise, sensor_noise, noise_known

Each job gets the folder ``DIR/jobs/<id>`` (its id: the name and the values that vary), written
in ``DIR/.scratch`` and renamed into place once ``job.json`` is written; a rerun skips complete
jobs and runs failed ones (``DIR/failed/<id>``) again. At the end ``DIR/summary.json``,
``summary.md`` and ``summary.png`` cover all jobs. Workers read every path of the plan
themselves: on a cluster the plan's files and DIR must be on storage every worker sees.
"""

import importlib

_API = {'load_plan': 'plan', 'PlanError': 'plan', 'SchedulerError': 'run'}


def __getattr__(name):
    """Load a public name on first use (the engine is imported only when a batch runs)."""
    if name not in _API:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'.{_API[name]}', __name__), name)
