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


"""Shape sampling: the poses and span points of the split trees are those of one tree."""

import numpy as np
import pytest

from rdsr_model.gvs import kinematics
from rdsr_model.gvs.kinematics import station_poses
from rdsr_model.gvs.sampling import ShapeSampler


def one_tree_shape(model, samples, span_points, q):
    """Sample poses, tip and span points from one tree through all of them (the first code)."""
    arcs = list(np.linspace(0.0, model.total_length, samples))
    for sensor in model.sensors:
        start = model.link_start[sensor.link]
        arcs += list(np.linspace(start + sensor.span[0], start + sensor.span[1], span_points))
    last = len(model.links) - 1
    tree, stations, _ = model.build_tree([model.locate(s) for s in arcs]
                                         + [(last, model.links[last].length)])
    poses = station_poses(tree, q, model.base)
    offsets = np.repeat(np.array([s.offset for s in model.sensors]), span_points, axis=0)
    ends = poses[stations[samples:-1]]
    points = ends[:, :3, 3] + np.einsum('nij,nj->ni', ends[:, :3, :3], offsets)
    return (poses[stations[:samples]], poses[stations[-1]],
            points.reshape(len(model.sensors), span_points, 3))


@pytest.mark.parametrize('compiled', [True, False])
def test_the_split_trees_give_the_poses_of_one(two_module, one_module, compiled):
    if compiled and not kinematics.compiled_available():
        pytest.skip('numba not installed')
    rng = np.random.default_rng(2)
    with kinematics.compiled_kernels(compiled):
        for model in (two_module, one_module):
            for span_points in (2, 5):
                sampler = ShapeSampler(model, 34, span_points)
                for _ in range(3):
                    q = rng.normal(size=model.dof) * 0.3
                    expected = one_tree_shape(model, 34, span_points, q)
                    for got, want in zip(sampler.shape(q), expected):
                        np.testing.assert_array_equal(got, want)
                    backbone, tip = sampler.poses(q)
                    np.testing.assert_array_equal(backbone, expected[0])
                    np.testing.assert_array_equal(tip, expected[1])
                    np.testing.assert_array_equal(sampler.spans(q), expected[2])


def test_without_span_points_there_are_none(two_module):
    sampler = ShapeSampler(two_module, 5)
    assert sampler.spans(np.zeros(two_module.dof)).shape == (len(two_module.sensors), 0, 3)
    assert sampler.tree.size == ShapeSampler(two_module, 5, span_points=3).tree.size
