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

"""The compiled path kernels agree with the numpy reference; their cache and allocations."""

import copy
import math

import numpy as np
import pytest

from support import central_difference, CONFIG
from rdsr_model.gvs import actuation, kinematics
from rdsr_model.gvs.actuation import PathPoint, PathSet
from rdsr_model.gvs.description import load_description, parse_description
from rdsr_model.gvs.model import PATH_POINTS_PER_LINK, PATH_POINTS_PER_SENSOR, RobotModel
from rdsr_model.gvs.yaml_config import read_yaml

numba = pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')
from numba.core.runtime import _nrt_python, rtsys  # noqa: E402

SIX = {'torsion': 2, 'bend_y': 3, 'bend_z': 3, 'stretch': 1, 'shear_y': 1, 'shear_z': 1}
STRAINS = {                   # A with one row (v along x), and three
    'paper': {'stretch': 0, 'bend_y': 3, 'bend_z': 3},
    'six': SIX,
    'shear_z': {'stretch': 0, 'bend_y': 3, 'bend_z': 3, 'shear_z': 1},
}


def four_modules():
    """Four bundled modules with connectors, each its own strains, rods ending at each tip."""
    data = read_yaml(CONFIG / 'rdsr_two_module.yaml')
    module, connector = data['robot']['links'][0], data['robot']['links'][1]
    links, reach = [], 0.0
    for k, strains in enumerate(('paper', 'six', 'shear_z', 'six')):
        link = copy.deepcopy(module)
        reach += link['length'] + (connector['length'] if k else 0.0)
        link.update(name=f'module_{k + 1}', strains=dict(STRAINS[strains]))
        link['rods'].update(rest_length=round(reach, 6), angle_offset=k * math.pi / 3)
        if k:
            links.append(dict(copy.deepcopy(connector), name=f'connector_{k}'))
        links.append(link)
    data['robot']['links'] = links
    return RobotModel(parse_description(data))


def two_modules(strains):
    overrides = [f'robot.links.{m}.strains={STRAINS[strains]}'.replace("'", '')
                 for m in ('module_1', 'module_2')]
    return RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))


MODELS = {f'two {s}': (lambda s=s: two_modules(s)) for s in STRAINS}
MODELS['four mixed'] = four_modules


ROWS = {'two paper': 1, 'two six': 3, 'two shear_z': 3, 'four mixed': 3}


@pytest.fixture(scope='module', params=sorted(MODELS))
def named_model(request):
    return request.param, MODELS[request.param]()


@pytest.fixture
def model(named_model):
    return named_model[1]


def path_sets(model):
    return {'rods': model.rod_paths, 'sensors': model.sensor_paths}


def evaluate(paths, q, forces, compiled):
    with kinematics.compiled_kernels(compiled):
        lengths, jacobian, cache = paths.lengths_and_jacobian(q)
        return paths.lengths(q), lengths, jacobian, paths.force_hessian(forces, cache)


def test_the_rows_of_a_and_the_locations(named_model):
    """A point per rod or sensor at each Gauss point of a link or span, summed as one."""
    name, model = named_model
    assert model.rod_paths._rows == model.sensor_paths._rows == ROWS[name]
    soft = sum(1 for link in model.description.links if hasattr(link, 'strains'))
    locations = {'rods': soft * PATH_POINTS_PER_LINK,
                 'sensors': len({(s.link, tuple(s.span)) for s in model.sensors})
                 * PATH_POINTS_PER_SENSOR}
    for which, paths in path_sets(model).items():
        assert paths._points[:, 3].sum() == locations[which]


def test_modes_of_several_strains_run_on_numpy_alone():
    """The compiled Hessian needs a strain per coordinate: else the set stays on numpy."""
    rng = np.random.default_rng(4)
    phi = rng.normal(size=(5, 6, 4)) * (rng.random(size=(1, 6, 4)) < 0.5)
    phi[:, :, 0] = 0.0
    phi[:, 1:3, 0] = 1.0                    # coordinate 0 moves bend_y and bend_z
    pieces = [[PathPoint(phi, np.full(5, 0.01), np.array([0.0, 0.01, 0.0]))],
              [PathPoint(phi, np.full(5, 0.01), np.array([0.0, 0.0, -0.02]))]]
    paths = PathSet(['a', 'b'], pieces, np.zeros(2))
    assert paths._arguments is None
    q, forces = rng.normal(size=4) * 0.3, np.array([1.0, -2.0])
    assert 'norm' in paths.lengths_and_jacobian(q)[2]           # the numpy code's cache
    hessian = paths.force_hessian(forces, paths.lengths_and_jacobian(q)[2])
    fd = central_difference(lambda y: paths.lengths_and_jacobian(y)[1].T @ forces, q)
    assert np.allclose(hessian, fd, atol=1e-8)


@pytest.mark.parametrize('scale', [1e-9, 0.3, 2.0])
@pytest.mark.parametrize('which', ['rods', 'sensors'])
def test_compiled_matches_numpy(model, which, scale):
    paths = path_sets(model)[which]
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = rng.normal(size=model.dof) * scale
        forces = rng.normal(size=len(paths.names))
        forces[0] = 0.0                                 # a free rod
        numpy_values = evaluate(paths, q, forces, False)
        for got, ref in zip(evaluate(paths, q, forces, True), numpy_values):
            assert got.shape == ref.shape
            assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize('which', ['rods', 'sensors'])
def test_compiled_lengths_are_the_rest_lengths_at_rest_and_linear_near(model, which):
    """Compiled l = rest + sum w (|v| - 1): exact at q = 0, within an ulp of first order near."""
    paths = path_sets(model)[which]
    rest = paths.rest if which == 'rods' else model.sensor_rest_lengths
    assert np.array_equal(paths.lengths(np.zeros(model.dof)), rest)
    q = np.random.default_rng(8).normal(size=model.dof) * 1e-10
    slope = paths.lengths_and_jacobian(np.zeros(model.dof))[1]
    assert np.all(np.abs(paths.lengths(q) - rest - slope @ q) <= np.spacing(rest))


def test_compiled_derivatives_against_differences(model):
    paths = model.rod_paths
    rng = np.random.default_rng(3)
    q = rng.normal(size=model.dof) * 0.3
    forces = rng.normal(size=len(paths.names))
    assert kinematics.using_compiled()
    _, dl, cache = paths.lengths_and_jacobian(q)
    assert 'call' in cache                                     # the compiled kernel's
    assert np.allclose(dl, central_difference(paths.lengths, q), atol=1e-9)
    hessian = paths.force_hessian(forces, cache)
    fd = central_difference(lambda y: paths.lengths_and_jacobian(y)[1].T @ forces, q)
    assert np.allclose(hessian, fd, atol=1e-8)
    assert np.array_equal(hessian, hessian.T)


def test_results_are_fresh_and_a_stale_cache_is_refilled(model):
    paths = model.rod_paths
    rng = np.random.default_rng(5)
    q1, q2 = rng.normal(size=(2, model.dof)) * 0.3
    forces = rng.normal(size=len(paths.names))
    l1, dl1, cache1 = paths.lengths_and_jacobian(q1)
    kept = l1.copy(), dl1.copy()
    expected = paths.force_hessian(forces, cache1)
    l2, dl2, cache2 = paths.lengths_and_jacobian(q2)       # overwrites the buffer
    assert np.array_equal(l1, kept[0]) and np.array_equal(dl1, kept[1])
    assert not np.allclose(l1, l2)
    q1[:] = q2                                               # the cache keeps its own q
    assert np.array_equal(paths.force_hessian(forces, cache1), expected)
    assert np.allclose(paths.force_hessian(forces, cache2), evaluate(paths, q2, forces, False)[3],
                       rtol=1e-12, atol=1e-12 * max(1.0, np.abs(expected).max()))
    with kinematics.compiled_kernels(False):
        numpy_cache = paths.lengths_and_jacobian(q2)[2]
    assert np.allclose(paths.force_hessian(forces, numpy_cache),
                       paths.force_hessian(forces, cache2), rtol=0, atol=1e-12)


def test_one_switch_turns_the_path_kernels_off(model, monkeypatch):
    def refuse(*args):
        raise AssertionError('a compiled path kernel ran')

    paths, q = model.rod_paths, np.zeros(model.dof)
    monkeypatch.setattr(actuation, '_KERNELS', (refuse, refuse, refuse))
    with kinematics.compiled_kernels(False):
        _, _, cache = paths.lengths_and_jacobian(q)
        paths.lengths(q)
        paths.force_hessian(np.ones(len(paths.names)), cache)
    with pytest.raises(AssertionError, match='compiled path kernel'):
        paths.lengths(q)


def test_wrong_sizes_are_refused_before_the_kernels(model):
    paths = model.rod_paths
    with pytest.raises(ValueError, match=rf'^q: shape \({model.dof + 1},\); expected'):
        paths.lengths(np.zeros(model.dof + 1))
    with pytest.raises(ValueError, match=r'^q: shape \(2, '):
        paths.lengths_and_jacobian(np.zeros((2, model.dof)))
    cache = paths.lengths_and_jacobian(np.zeros(model.dof))[2]
    expected = rf'^forces: shape \(2,\); expected \({len(paths.names)},\)$'
    with pytest.raises(ValueError, match=expected):
        paths.force_hessian(np.zeros(2), cache)


def test_kernels_allocate_a_fixed_number_per_call():
    """Numba wraps each array argument (one allocation each); the Hessian adds its three."""
    _nrt_python.memsys_enable_stats()
    try:
        counts = []
        for model in (two_modules('six'), four_modules()):
            p = model.rod_paths
            q = np.random.default_rng(2).normal(size=model.dof) * 0.3
            lengths, jacobian = np.zeros(p.straight.size), np.zeros((p.straight.size, p.dof))
            hessian = np.zeros((p.dof, p.dof))
            forces = np.ones(len(p.names))
            calls = [
                (actuation._KERNELS[0], (q, *p._arguments, p.rest, lengths)),
                (actuation._KERNELS[1], (q, *p._arguments, p.rest, lengths, jacobian)),
                (actuation._KERNELS[2], (forces, *p._arguments, p._strain_of, hessian)),
            ]
            row = []
            for kernel, args in calls:
                kernel(*args)                   # compiled (or loaded) before counting
                before = rtsys.get_allocation_stats().alloc
                kernel(*args)
                row.append(rtsys.get_allocation_stats().alloc - before
                           - sum(isinstance(a, np.ndarray) for a in args))
            counts.append((p.weights.size, row))
    finally:
        _nrt_python.memsys_disable_stats()
    (few, small), (many, large) = counts
    assert many > 2 * few
    assert small == large == [0, 0, 3], counts
