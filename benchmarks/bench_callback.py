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
In-process cost of the model node's callback, part by part (prints figures; not a test).

``ModelCore.on_rod_lengths``, from a rod-length command to every output built and handed to
``publish`` (a no-op here: no DDS), on the two-module robot hanging under gravity (+x) with
a 200 gf tip load along gravity, over warm 1 mm steps. The parts are timed inside the real
callback by wrapping the functions it calls (a wrapper costs well under 1 us): the solve
(strain selection included), the equilibrium checks, shape sampling, each output's message
building, and the diagnostics. Per message backend (rclpy classes if importable, rosbags)
and strain preset (``auto``, which picks medium here, and ``paper``).

The message builders of the commit before this benchmark (``_Baseline``, the same code kept
here) run on the same inputs in the same run, so their ratio to the current ones is
measured, not remembered; so does the numpy ``matrix_to_quaternion`` against the compiled one,
and the checks and the shape sampling as they were before issue #14 (``_BaselineChecks``:
scipy's null space and np.allclose; the validity link by link in numpy; one pose tree
through the samples and the span points, sampled on every command). The stability check's
verdict is a Cholesky factorisation; its eigenvalue is computed only when read, which the
callback does for a published status (in "diagnostics") or an unstable verdict: the table's
"eigenvalue read" row is that case.

Usage: ``python benchmarks/bench_callback.py [--steps 300] [--backends rclpy rosbags]``
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import gc  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from collections import defaultdict  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import null_space  # noqa: E402

from rdsr_model.cores import messages as msgs  # noqa: E402
from rdsr_model.cores import model_core  # noqa: E402
from rdsr_model.gvs import checks  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths  # noqa: E402
from rdsr_model.gvs.kinematics import REST_STRAIN, station_poses  # noqa: E402
from rdsr_model.maths import rotations  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402

# The parts of the callback, by the function of model_core (or of its estimator) that does it.
_PARTS = (
    ('input: command, tip load', 'values_by_name'),
    ('solve', None),
    ('checks: stability', None),
    ('checks: validity', None),
    ('sampling: shape', None),
    ('sampling: sensor lengths', 'sensor_lengths'),
    ('message: backbone PoseArray', 'pose_array'),
    ('message: tip PoseStamped', 'pose_stamped'),
    ('message: JointStates (2)', 'joint_state'),
    ('diagnostics', None),
)
_SOMETIMES = ('sampling: span points (with markers)', 'sampling: strains (with markers)',
              'message: markers (when due)')
_ALL_PARTS = tuple(part for part, _ in _PARTS) + _SOMETIMES


def factories(names: list[str]) -> dict[str, msgs.MessageFactory]:
    """Return the message factories asked for that are installed."""
    out = {}
    if 'rclpy' in names:
        try:
            out['rclpy'] = msgs.MessageFactory.for_rclpy()
            out['rclpy'].new('geometry_msgs/msg/PoseArray')
        except ImportError:
            print('rclpy message classes not importable: rclpy skipped')
            out.pop('rclpy', None)
    if 'rosbags' in names:
        from rosbags.typesys import get_typestore, Stores
        out['rosbags'] = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
    return out


class _Timers:
    """Wraps callables so each call's time adds to a named part."""

    def __init__(self):
        self.times: dict[str, list[float]] = defaultdict(list)
        self.pending: dict[str, float] = defaultdict(float)

    def wrap(self, part: str, fn):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.pending[part] += time.perf_counter() - t0
        return timed

    def flush(self) -> None:
        """Close one callback: every part's time of it (0 if it did not run) is one sample."""
        for part in _ALL_PARTS:
            self.times[part].append(self.pending.pop(part, 0.0))


class _Baseline:
    """The message builders as they were before this benchmark (same results, the old way)."""

    def __init__(self, factory: msgs.MessageFactory):
        self.f = factory

    def header(self, stamp, frame_id):
        sec, nanosec = divmod(msgs.check_stamp(stamp), 1_000_000_000)
        return self.f.new('std_msgs/msg/Header',
                          stamp=self.f.new('builtin_interfaces/msg/Time', sec=sec,
                                           nanosec=nanosec),
                          frame_id=frame_id)

    def poses(self, xyz, quaternions):
        f = self.f
        rows = zip(np.asarray(xyz, dtype=float).tolist(),
                   np.asarray(quaternions, dtype=float).tolist())
        if not f._fill_in_place:
            return [f.new('geometry_msgs/msg/Pose',
                          position=f.new('geometry_msgs/msg/Point', x=p[0], y=p[1], z=p[2]),
                          orientation=f.new('geometry_msgs/msg/Quaternion', x=q[0], y=q[1],
                                            z=q[2], w=q[3]))
                    for p, q in rows]
        pose, out = f.message_class('geometry_msgs/msg/Pose'), []
        for (x, y, z), (qx, qy, qz, qw) in rows:
            m = pose()
            position, orientation = m.position, m.orientation
            position.x, position.y, position.z = x, y, z
            orientation.x, orientation.y, orientation.z, orientation.w = qx, qy, qz, qw
            out.append(m)
        return out

    def pose_array(self, stamp, frame_id, poses):
        return self.f.new('geometry_msgs/msg/PoseArray', header=self.header(stamp, frame_id),
                          poses=self.poses(poses[:, :3, 3],
                                           rotations.matrix_to_quaternion_numpy(
                                               poses[:, :3, :3])))

    def pose_stamped(self, stamp, frame_id, g):
        q = rotations.matrix_to_quaternion_numpy(g[:3, :3])
        return self.f.new('geometry_msgs/msg/PoseStamped', header=self.header(stamp, frame_id),
                          pose=self.poses(g[None, :3, 3], q[None])[0])

    def joint_state(self, stamp, names, position=(), effort=()):
        f = self.f
        return f.new('sensor_msgs/msg/JointState', header=self.header(stamp, ''),
                     name=list(names), position=f.floats(position), velocity=f.floats(()),
                     effort=f.floats(effort))


class _BaselineChecks:
    """The checks and the shape sampling as they were before issue #14 (same results)."""

    def __init__(self, sampler, validity: checks.ValidityCheck):
        model = sampler.model
        self.model, self.validity = model, validity
        arcs = list(sampler.arc_length)
        for sensor in model.sensors:
            start = model.link_start[sensor.link]
            arcs += list(np.linspace(start + sensor.span[0], start + sensor.span[1],
                                     sampler.span_points))
        last = len(model.links) - 1
        self.tree, stations, _ = model.build_tree([model.locate(s) for s in arcs]
                                                  + [(last, model.links[last].length)])
        samples = sampler.arc_length.size
        self.stations, self.tip_station = stations[:samples], stations[-1]
        self.span_stations, self.offsets = stations[samples:-1], sampler.offsets

    @staticmethod
    def stability(problem, x, lengths, jacobian):
        jac = problem.evaluate(x, lengths)[1] if jacobian is None else jacobian
        n = problem.dof
        scale = 1.0 / np.sqrt(np.abs(np.diag(problem.stiffness)))
        tangent = scale[:, None] * jac[:n, :n] * scale[None, :]
        constraints = jac[n:, :n] * scale[None, :]
        basis = null_space(constraints) if constraints.size else np.eye(n)
        if basis.shape[1] == 0:
            return checks.Stability(stable=True, min_eigenvalue=np.inf)
        reduced = basis.T @ tangent @ basis
        if np.allclose(reduced, reduced.T, rtol=1e-9, atol=1e-12 * np.abs(reduced).max()):
            smallest = float(np.linalg.eigvalsh(0.5 * (reduced + reduced.T))[0])
        else:
            smallest = float(np.min(np.linalg.eigvals(reduced).real))
        return checks.Stability(stable=smallest > 1e-9, min_eigenvalue=smallest)

    def warnings(self, q, rod_forces):
        check, out = self.validity, []
        xi = (check.phi @ q).reshape(-1, 6) + REST_STRAIN
        for (link, x), start, stop in zip(check.links, check.starts[:-1], check.starts[1:]):
            w, v = xi[start:stop, :3], xi[start:stop, 3:]
            dy, dz = link.body.outer_radius * check.cos, link.body.outer_radius * check.sin
            axial = v[:, 0:1] + w[:, 1:2] * dz - w[:, 2:3] * dy
            lateral_y = v[:, 1:2] - w[:, 0:1] * dz
            lateral_z = v[:, 2:3] + w[:, 0:1] * dy
            least = axial.min(axis=1)
            if np.any(least <= 0.0):
                at = x[int(np.argmin(least))]
                out.append(f'{link.name}: the section inverts at {1e3 * at:.1f} mm (an outer '
                           'fibre turns past the section plane)')
            stretch = np.sqrt(axial**2 + lateral_y**2 + lateral_z**2)
            strain = np.abs(stretch - 1.0).max()
            if strain > check.limits.max_material_strain:
                out.append(f'{link.name}: surface strain {strain:.2f} beyond the linear material '
                           f'law (max_material_strain {check.limits.max_material_strain:g})')
        for rod, force, critical in zip(self.model.rods, rod_forces, check.buckling):
            if -force > critical:
                out.append(f'{rod.name}: pushed with {-force:.2f} N, beyond its buckling load '
                           f'in the channel ({critical:.2f} N)')
            if abs(force) > check.limits.max_rod_force:
                out.append(f'{rod.name}: force {force:.2f} N beyond max_rod_force '
                           f'{check.limits.max_rod_force:g} N')
        return out

    def shape(self, q):
        poses = station_poses(self.tree, q, self.model.base)
        ends = poses[self.span_stations]
        points = ends[:, :3, 3] + np.einsum('nij,nj->ni', ends[:, :3, :3], self.offsets)
        return (poses[self.stations], poses[self.tip_station],
                points.reshape(len(self.model.sensors), -1, 3))


def commands(model, steps: int, rng: np.random.Generator) -> np.ndarray:
    """Rod-length commands moving by 1 mm per rod per step (a slow bend and back)."""
    start = arc_rod_lengths(model, [(0.160, np.deg2rad(25.0), 0.4),
                                    (0.160, np.deg2rad(15.0), -0.3)])
    walk = np.cumsum(rng.choice([-1e-3, 1e-3], size=(steps, start.size)), axis=0)
    return start + 0.02 * np.tanh(walk / 0.02)


def median_us(values) -> float:
    return 1e6 * float(np.median(values)) if len(values) else float('nan')


def run(factory: msgs.MessageFactory, strains: str, steps: int, seed: int) -> None:
    """Drive one core over warm steps; print its callback's parts and the builders' ratios."""
    kept = []
    core = model_core.ModelCore(factory, lambda topic, m: kept.append(m),
                                {'strains': strains, 'marker_period': 0.033})
    est = core.estimator
    model = est.model
    stamp0 = 10**9
    lengths = commands(model, steps + 40, np.random.default_rng(seed))
    names = [rod.name for rod in model.rods if rod.actuated]
    period = 2_000_000   # 500 Hz stamps: markers every 17th command, diagnostics every 50th

    def command(k):
        """Return command k; the tip load (the same) comes again every 50 (never stale)."""
        stamp = stamp0 + k * period
        if k % 50 == 0:
            assert core.on_tip_wrench(msgs.wrench_stamped(
                factory, stamp, 'base_link', [200 * GRAM_FORCE, 0, 0, 0, 0, 0]))
        return msgs.joint_state(factory, stamp, names, position=lengths[k]), stamp

    for k in range(20):             # warm: the strain decision, first solves
        core.on_rod_lengths(command(k)[0])
    timers = _Timers()
    originals = {}
    wrapped = {'values_by_name': (msgs, 'values_by_name'),
               'sensor_lengths': (model_core, 'sensor_lengths'),
               'pose_array': (msgs, 'pose_array'), 'pose_stamped': (msgs, 'pose_stamped'),
               'joint_state': (msgs, 'joint_state'),
               'backbone_markers': (model_core, 'backbone_markers'),
               'strains_of': (model_core, 'strains_of')}
    labels = dict((fn, part) for part, fn in _PARTS if fn)
    labels.update(backbone_markers=_SOMETIMES[2], strains_of=_SOMETIMES[1])
    for name, (module, attr) in wrapped.items():
        originals[name] = getattr(module, attr)
        setattr(module, attr, timers.wrap(labels[name], originals[name]))
    solve, report, kept_stability = est.selector.solve, core.report, core.stability
    rungs = []

    def solved(*args):
        selection = solve(*args)
        rungs.append((selection.result.problem.dof, selection.decided, selection.checked))
        return selection

    est.selector.solve = timers.wrap('solve', solved)
    core.report = timers.wrap('diagnostics', report)
    core.stability = timers.wrap('checks: stability', kept_stability)
    core._load_for = timers.wrap('input: command, tip load', core._load_for)
    for rung in est.rungs.values():
        rung.sampler.poses = timers.wrap('sampling: shape', rung.sampler.poses)
        rung.sampler.spans = timers.wrap(_SOMETIMES[0], rung.sampler.spans)
        rung.validity.warnings = timers.wrap('checks: validity', rung.validity.warnings)
    total = []
    gc.collect()
    try:
        for k in range(20, 20 + steps):
            msg, msg_stamp = command(k)
            kept.clear()
            t0 = time.perf_counter()
            assert core.on_rod_lengths(msg), core.last_error
            total.append(time.perf_counter() - t0)
            assert model_core.ModelCore._load_for(core, msg_stamp)[0] == 'base'  # not stale
            timers.flush()
    finally:
        for name, (module, attr) in wrapped.items():
            setattr(module, attr, originals[name])
        est.selector.solve, core.report, core.stability = solve, report, kept_stability
        del core._load_for
        for rung in est.rungs.values():
            del rung.sampler.poses, rung.sampler.spans, rung.validity.warnings
    used = ', '.join(f'{dof} DOF {n}x' for dof, n in
                     zip(*np.unique([dof for dof, _, _ in rungs], return_counts=True)))
    decided, checked = (sum(column) for column in list(zip(*rungs))[1:])
    print(f'\n## {factory_name(factory)} messages, strains {strains}, {steps} warm 1 mm steps: '
          f'solved on {used}; {decided} with a strain decision and {checked} with a check of '
          'the rung (in the solve)')
    print(f'{"part":40s} {"median us":>10s} {"mean us":>9s}')
    times = timers.times
    for part in _ALL_PARTS:
        values = [t for t in times[part] if t > 0.0] if part in _SOMETIMES else times[part]
        print(f'{part:40s} {median_us(values):10.1f} {1e6 * np.mean(values):9.1f}')
    solve_t = np.array(times['solve'])
    rest = np.array(total) - solve_t
    print(f'{"whole callback":40s} {median_us(total):10.1f} {1e6 * np.mean(total):9.1f}')
    print(f'{"callback without the solve":40s} {median_us(rest):10.1f} {1e6 * np.mean(rest):9.1f}')
    parts = np.sum([times[part] for part in _ALL_PARTS], axis=0)
    other = np.array(total) - parts
    print(f'{"  not in a part above":40s} {median_us(other):10.1f} {1e6 * np.mean(other):9.1f}')
    allocations(core, command, range(20 + steps, 40 + steps))
    checks_and_sampling(core, steps)
    builders(factory, core, steps)


def checks_and_sampling(core, repeats: int) -> None:
    """Time the checks and the sampling against the baseline's on the last command's solution."""
    est = core.estimator
    rung = est.rung(est.selector.current)
    result = core.last_good
    problem, x, q, forces = result.problem, result.x, result.q, result.rod_forces
    lengths = problem.model.rod_paths.lengths(q)[problem.active]
    old = _BaselineChecks(rung.sampler, rung.validity)
    cases = (
        ('stability (the solver\'s Jacobian)',
         lambda: checks.stability(problem, x, lengths, result.jacobian,
                                  margin=model_core.STALE_JACOBIAN_MARGIN),
         lambda: old.stability(problem, x, lengths, result.jacobian)),
        ('stability (Jacobian evaluated)', lambda: checks.stability(problem, x, lengths),
         lambda: old.stability(problem, x, lengths, None)),
        ('stability, eigenvalue read (a status)',
         lambda: _eigenvalue_read(checks.stability(problem, x, lengths, result.jacobian,
                                                   margin=model_core.STALE_JACOBIAN_MARGIN)),
         lambda: old.stability(problem, x, lengths, result.jacobian)),
        ('validity', lambda: rung.validity.warnings(q, forces),
         lambda: old.warnings(q, forces)),
        ('shape: poses (every command)', lambda: rung.sampler.poses(q),
         lambda: old.shape(q)),
        ('shape: with span points (markers)', lambda: rung.sampler.shape(q),
         lambda: old.shape(q)),
    )
    print(f'\n{"check or sampling, same inputs":40s} {"before us":>10s} {"now us":>9s} '
          f'{"ratio":>6s}  (compiled checks: {checks.compiled_checks()})')
    for label, new, before in cases:
        a, b = new(), before()
        if isinstance(a, checks.Stability):
            same = a.stable == b.stable and abs(a.min_eigenvalue - b.min_eigenvalue) <= 1e-12
        else:
            same = all(np.array_equal(u, v) for u, v in zip(a, b))
        t_new, t_old = _median_call(new, repeats), _median_call(before, repeats)
        print(f'{label:40s} {1e6 * t_old:10.1f} {1e6 * t_new:9.1f} {t_old / t_new:6.2f}'
              f'{"" if same else "  DIFFERENT RESULTS"}')


def _eigenvalue_read(check: checks.Stability) -> checks.Stability:
    """Return ``check`` with its eigenvalue computed, as a published status reads it."""
    check.min_eigenvalue
    return check


def allocations(core, command, steps) -> None:
    """Print the numba runtime allocations and the Python heap peak of warm callbacks."""
    try:
        from numba.core.runtime import _nrt_python, rtsys
    except ImportError:
        print('numba not installed: no runtime allocations to count')
        return
    est = core.estimator
    solve, in_solve = est.selector.solve, []

    def counted(*args):
        before = rtsys.get_allocation_stats().alloc
        try:
            return solve(*args)
        finally:
            in_solve.append(rtsys.get_allocation_stats().alloc - before)

    _nrt_python.memsys_enable_stats()
    est.selector.solve = counted
    whole, peaks = [], []
    tracemalloc.start()
    try:
        for k in steps:
            msg = command(k)[0]
            current = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            before = rtsys.get_allocation_stats().alloc
            assert core.on_rod_lengths(msg), core.last_error
            whole.append(rtsys.get_allocation_stats().alloc - before)
            peaks.append(tracemalloc.get_traced_memory()[1] - current)
    finally:
        tracemalloc.stop()
        _nrt_python.memsys_disable_stats()
        del est.selector.solve
    print(f'numba runtime allocations per callback: median {np.median(whole):.0f} '
          f'(in the solve {np.median(in_solve):.0f}; each array argument of a kernel call '
          f'counts one); Python heap peak per callback (tracemalloc): median '
          f'{np.median(peaks) / 1024:.1f} KiB')


def factory_name(factory: msgs.MessageFactory) -> str:
    return 'rclpy' if factory._fill_in_place else 'rosbags'


def builders(factory: msgs.MessageFactory, core, repeats: int) -> None:
    """Time the current message builders against the baseline's on the same last shape."""
    est = core.estimator
    rung = est.rung(est.selector.current)
    result = core.last_good
    backbone, tip, _ = rung.sampler.shape(result.q)
    lengths = model_core.sensor_lengths(rung.model, result.q)
    forces = result.rod_forces[est.actuated]
    old = _Baseline(factory)
    stamp = 123 * 10**9 + 456
    cases = (
        ('PoseArray', lambda: msgs.pose_array(factory, stamp, 'base_link', backbone),
         lambda: old.pose_array(stamp, 'base_link', backbone)),
        ('PoseStamped', lambda: msgs.pose_stamped(factory, stamp, 'base_link', tip),
         lambda: old.pose_stamped(stamp, 'base_link', tip)),
        ('JointState (rod forces)',
         lambda: msgs.joint_state(factory, stamp, est.rod_names, effort=forces),
         lambda: old.joint_state(stamp, est.rod_names, effort=forces)),
        ('JointState (sensor lengths)',
         lambda: msgs.joint_state(factory, stamp, est.sensor_names, position=lengths),
         lambda: old.joint_state(stamp, est.sensor_names, position=lengths)),
        (f'matrix_to_quaternion ({len(backbone)} poses)',
         lambda: rotations.matrix_to_quaternion(backbone[:, :3, :3]),
         lambda: rotations.matrix_to_quaternion_numpy(backbone[:, :3, :3])),
    )
    print(f'\n{"builder, same inputs":40s} {"before us":>10s} {"now us":>9s} {"ratio":>6s}')
    new_sum = old_sum = 0.0
    for label, new, before in cases:
        same = _same(new(), before())
        t_new, t_old = _median_call(new, repeats), _median_call(before, repeats)
        if not label.startswith('matrix'):
            new_sum, old_sum = new_sum + t_new, old_sum + t_old
        print(f'{label:40s} {1e6 * t_old:10.1f} {1e6 * t_new:9.1f} {t_old / t_new:6.2f}'
              f'{"" if same else "  DIFFERENT RESULTS"}')
    print(f'{"the four per-command outputs":40s} {1e6 * old_sum:10.1f} {1e6 * new_sum:9.1f} '
          f'{old_sum / new_sum:6.2f}')
    if factory._fill_in_place:
        # What rclpy's publish does first (the C conversion), without DDS.
        from rclpy.serialization import serialize_message
        built, before = cases[0][1](), cases[0][2]()
        t_new = _median_call(lambda: serialize_message(built), repeats)
        t_old = _median_call(lambda: serialize_message(before), repeats)
        print(f'{"serialise the PoseArray (rclpy)":40s} {1e6 * t_old:10.1f} {1e6 * t_new:9.1f} '
              f'{t_old / t_new:6.2f}')


def _median_call(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def _same(a, b) -> bool:
    """Compare two messages (or arrays) field by field, numbers exactly."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, (list, tuple)) or type(a).__name__ == 'array':
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if hasattr(a, '__dataclass_fields__'):
        names = [n for n in a.__dataclass_fields__ if n != '__msgtype__']
    elif hasattr(a, '__slots__'):
        names = [n[1:] for n in a.__slots__ if n != '_check_fields']
    else:
        return a == b
    return all(_same(getattr(a, n), getattr(b, n)) for n in names)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--steps', type=int, default=300)
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--backends', nargs='+', default=['rclpy', 'rosbags'])
    parser.add_argument('--strains', nargs='+', default=['auto', 'paper'])
    args = parser.parse_args()
    print(f'compiled quaternions: {rotations.compiled_quaternions()}')
    for name, factory in factories(args.backends).items():
        for strains in args.strains:
            run(factory, strains, args.steps, args.seed)


if __name__ == '__main__':
    main()
