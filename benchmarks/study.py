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
What accuracy costs in time: a reproducible sweep of the discretisation and solver settings.

Cases: the paper's 'S' and 'C' commands and random paper configurations, hanging under
gravity, without and with a 300 gf tip load. For each setting: median and p95 solve time,
cold (from straight) and warm (a 1 mm rod step from the solution), and the largest tip and
sensor-length errors against a converged reference (the highest settings). Also the time
each effect costs (gravity, tip load, rod stiffness, torsion and shear strains).

Usage: ``taskset -c 0 python benchmarks/study.py --out study [--update-readme]``
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import asdict, dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler, sensor_lengths  # noqa: E402
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402

GRAVITY = [9.81, 0.0, 0.0]
S_COMMAND = np.array([150, 160, 180, 310, 310, 340]) / 1000
C_COMMAND = np.array([160, 145, 160, 290, 290, 320]) / 1000
README_BEGIN, README_END = '<!-- study:begin -->', '<!-- study:end -->'


@dataclass(frozen=True)
class Setting:
    bending: int = 3
    stretch: int = 0
    intervals: int = 4
    zanna: int = 4
    tolerance: float = 1e-10
    torsion: int = -1
    shear: int = -1
    gravity: bool = True
    tip_load: bool = True
    rod_stiffness: bool = True

    def label(self) -> str:
        extra = ''
        if self.torsion >= 0 or self.shear >= 0:
            extra = f' tw{self.torsion} sh{self.shear}'
        return (f'b{self.bending} e{self.stretch} n{self.intervals} z{self.zanna} '
                f'tol{self.tolerance:.0e}{extra}')

    def model(self) -> RobotModel:
        strains = {'stretch': self.stretch, 'bend_y': self.bending, 'bend_z': self.bending}
        if self.torsion >= 0:
            strains['torsion'] = self.torsion
        if self.shear >= 0:
            strains['shear_y'] = strains['shear_z'] = self.shear
        text = '{' + ', '.join(f'{k}: {v}' for k, v in strains.items()) + '}'
        overrides = [f'robot.links.{m}.{k}' for m in ('module_1', 'module_2') for k in (
            f'strains={text}', f'discretization.intervals={self.intervals}',
            f'discretization.zanna_order={self.zanna}')]
        return RobotModel(load_description(config_path('rdsr_two_module.yaml'), overrides))


DEFAULT = Setting()
REFERENCE = Setting(bending=7, stretch=5, intervals=16, zanna=4, tolerance=1e-13)


def cases(seed: int, count: int) -> list[tuple[str, np.ndarray, float]]:
    """(name, rod lengths, load gf): S, C and random paper configurations, 0 and 300 gf."""
    model = DEFAULT.model()
    rng = np.random.default_rng(seed)
    commands = [('S', S_COMMAND), ('C', C_COMMAND)]
    commands += [(f'random {i}', arc_rod_lengths(model, random_arcs(model, rng)))
                 for i in range(count)]
    return [(name, lengths, grams) for name, lengths in commands for grams in (0.0, 300.0)]


def solve_all(setting: Setting, problems: list, repeats: int = 3) -> dict:
    """Solve every case cold and warm; times in ms, tip and sensor lengths per case."""
    model = setting.model()
    sampler = ShapeSampler(model, 2)
    options = SolverOptions(tolerance=setting.tolerance)
    solvers = {}
    cold, warm, tips, sensors = [], [], [], []
    for _, lengths, grams in problems:
        grams = grams if setting.tip_load else 0.0
        key = grams
        if key not in solvers:
            scene = Scene(gravity=GRAVITY if setting.gravity else [0, 0, 0],
                          tip_wrench=[grams * GRAM_FORCE, 0, 0, 0, 0, 0] if grams else None,
                          rod_stiffness=setting.rod_stiffness)
            solvers[key] = StaticsSolver(StaticsProblem(model, scene), options)
        solver = solvers[key]
        solver.solve(lengths)          # first solve of a problem: caches and compiled kernels
        best_cold, best_warm = np.inf, np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = solver.solve(lengths).require()
            best_cold = min(best_cold, time.perf_counter() - t0)
            step = lengths + 1e-3 * np.sign(np.sin(np.arange(lengths.size) + 1.0))
            t0 = time.perf_counter()
            solver.solve(step, result).require()
            best_warm = min(best_warm, time.perf_counter() - t0)
        cold.append(1e3 * best_cold)
        warm.append(1e3 * best_warm)
        tips.append(sampler.poses(result.q)[1][:3, 3])
        sensors.append(sensor_lengths(model, result.q))
    return {'cold_ms': np.array(cold), 'warm_ms': np.array(warm), 'tips': np.array(tips),
            'sensors': np.array(sensors), 'dof': model.dof}


def row(setting: Setting, data: dict, reference: dict, group: str) -> dict:
    tip_error = np.linalg.norm(data['tips'] - reference['tips'], axis=1)
    sensor_error = np.abs(data['sensors'] - reference['sensors']).max(axis=1)
    return {
        'group': group, 'setting': setting.label(), 'params': asdict(setting),
        'dof': data['dof'],
        'cold_median_ms': float(np.median(data['cold_ms'])),
        'cold_p95_ms': float(np.percentile(data['cold_ms'], 95)),
        'warm_median_ms': float(np.median(data['warm_ms'])),
        'warm_p95_ms': float(np.percentile(data['warm_ms'], 95)),
        'tip_error_max_mm': float(1e3 * tip_error.max()),
        'tip_error_median_mm': float(1e3 * np.median(tip_error)),
        'sensor_error_max_mm': float(1e3 * sensor_error.max()),
    }


def sweep() -> list[tuple[str, Setting]]:
    out = [('default', DEFAULT)]
    out += [('bending order', replace(DEFAULT, bending=b)) for b in range(0, 6) if b != 3]
    out += [('stretch order', replace(DEFAULT, stretch=e)) for e in (1, 2)]
    out += [('intervals x Zanna order', replace(DEFAULT, intervals=n, zanna=z))
            for z in (2, 4) for n in (1, 2, 4, 8) if (n, z) != (4, 4)]
    out += [('tolerance', replace(DEFAULT, tolerance=t)) for t in (1e-6, 1e-8, 1e-12)]
    out += [('bending order x intervals', replace(DEFAULT, bending=b, intervals=n))
            for b in (2, 4, 5) for n in (2, 8)]
    out += [('stretch x bending x intervals', replace(DEFAULT, stretch=e, bending=b, intervals=n))
            for e in (1, 2, 3) for b in (2, 3, 4) for n in (2, 4, 8)
            if (b, n) != (3, 4) or e == 3]
    return out


def effects() -> list[tuple[str, Setting]]:
    """List the effect settings: the default without each effect, and with extra strains."""
    return [
        ('all effects (default)', DEFAULT),
        ('without gravity', replace(DEFAULT, gravity=False)),
        ('without the tip load', replace(DEFAULT, tip_load=False)),
        ('without any load (no kinematics)', replace(DEFAULT, gravity=False, tip_load=False)),
        ('without rod stiffness', replace(DEFAULT, rod_stiffness=False)),
        ('with torsion (order 1)', replace(DEFAULT, torsion=1)),
        ('with torsion and shear (order 1, 0)', replace(DEFAULT, torsion=1, shear=0)),
    ]


def pareto(rows: list[dict], x: str, y: str) -> list[int]:
    """Return the indices of the rows not dominated in (x, y), both to be minimised."""
    keep = []
    for i, a in enumerate(rows):
        dominated = any(b[x] <= a[x] and b[y] <= a[y] and (b[x] < a[x] or b[y] < a[y])
                        for j, b in enumerate(rows) if j != i)
        if not dominated:
            keep.append(i)
    return sorted(keep, key=lambda i: rows[i][x])


def progress(done: int, total: int, label: str) -> None:
    if sys.stderr.isatty():
        bar = '#' * int(25 * done / total)
        sys.stderr.write(f'\rstudy [{bar:<25}] {done}/{total} {label:<40}')
        if done == total:
            sys.stderr.write('\n')
        sys.stderr.flush()


def plot(rows: list[dict], front: list[int], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    x = [r['warm_median_ms'] for r in rows]
    y = [max(r['tip_error_max_mm'], 1e-7) for r in rows]
    ax.scatter(x, y, s=18, color='0.6', label='settings')
    ax.plot([x[i] for i in front], [y[i] for i in front], 'o-', color='C3', label='Pareto front')
    for i in front:
        ax.annotate(rows[i]['setting'], (x[i], y[i]), fontsize=6, xytext=(4, 2),
                    textcoords='offset points')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('warm solve time, median (ms)')
    ax.set_ylabel('largest tip error against the reference (mm)')
    ax.set_title('What accuracy costs in time (two-module robot, gravity, 0/300 gf)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def markdown(rows: list[dict], effect_rows: list[dict], front: list[int], meta: dict) -> str:
    lines = [f"Measured on {meta['date']}, {meta['cases']} cases (S, C, {meta['random']} random "
             'paper configurations; 0 and 300 gf; hanging under gravity), one core. Errors are '
             f"against the reference setting `{meta['reference']}`.", '',
             '| setting | DOF | cold median / p95 (ms) | warm median / p95 (ms) | '
             'tip error max (mm) | sensor error max (mm) | Pareto |',
             '|---|---|---|---|---|---|---|']
    for i, r in enumerate(rows):
        lines.append(
            f"| {r['setting']} | {r['dof']} | {r['cold_median_ms']:.2f} / {r['cold_p95_ms']:.2f} "
            f"| {r['warm_median_ms']:.2f} / {r['warm_p95_ms']:.2f} | "
            f"{r['tip_error_max_mm']:.2e} | {r['sensor_error_max_mm']:.2e} | "
            f"{'yes' if i in front else ''} |")
    lines += ['', 'What each effect costs (default discretisation):', '',
              '| scene | cold median (ms) | warm median (ms) |', '|---|---|---|']
    for r in effect_rows:
        lines.append(f"| {r['group']} | {r['cold_median_ms']:.2f} | {r['warm_median_ms']:.2f} |")
    best = min((rows[i] for i in front if rows[i]['tip_error_max_mm'] < 0.1),
               key=lambda r: r['warm_median_ms'], default=None)
    default = next(r for r in rows if r['group'] == 'default')
    lines += ['', f"The paper's discretisation (the default, `{default['setting']}`) reaches "
              f"{default['tip_error_max_mm']:.2f} mm at {default['warm_median_ms']:.2f} ms warm."]
    if best is not None:
        lines += [f"Recommended where every tip error must stay below 0.1 mm: "
                  f"`{best['setting']}`, "
                  f"the cheapest such setting on the front ({best['warm_median_ms']:.2f} ms warm, "
                  f"{best['tip_error_max_mm']:.3f} mm): under load the axial force varies "
                  'along the body, so the stretch strain needs a higher order sooner than the '
                  'bending.']
    return '\n'.join(lines) + '\n'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', required=True, help='directory for results.json, study.md, PNG')
    parser.add_argument('--random', type=int, default=6, help='random paper configurations')
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--update-readme', action='store_true',
                        help='rewrite the study section of README.md with these results')
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    problems = cases(args.seed, args.random)
    plan = [('reference', REFERENCE)] + sweep() + effects()
    results, effect_rows, reference = [], [], None
    for k, (group, setting) in enumerate(plan, start=1):
        progress(k - 1, len(plan), setting.label())
        data = solve_all(setting, problems)
        if group == 'reference':
            reference = data
            continue
        entry = row(setting, data, reference, group)
        if (group, setting) in effects():
            effect_rows.append(entry)
        else:
            results.append(entry)
    progress(len(plan), len(plan), 'done')
    front = pareto(results, 'warm_median_ms', 'tip_error_max_mm')
    meta = {'date': time.strftime('%Y-%m-%d'), 'cases': len(problems), 'random': args.random,
            'reference': REFERENCE.label()}
    (out / 'results.json').write_text(json.dumps(
        {'meta': meta, 'settings': results, 'effects': effect_rows,
         'pareto': [results[i]['setting'] for i in front]}, indent=2))
    plot(results, front, out / 'pareto.png')
    text = markdown(results, effect_rows, front, meta)
    (out / 'study.md').write_text(text)
    print(text)
    if args.update_readme:
        readme = Path(__file__).resolve().parent.parent / 'README.md'
        docs = readme.parent / 'docs'
        docs.mkdir(exist_ok=True)
        plot(results, front, docs / 'study_pareto.png')
        body = readme.read_text()
        start, end = body.index(README_BEGIN) + len(README_BEGIN), body.index(README_END)
        section = '\n\n![error against time](docs/study_pareto.png)\n\n' + text + '\n'
        readme.write_text(body[:start] + section + body[end:])


if __name__ == '__main__':
    main()
