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

"""Scenes: which effects are simulated, and their inputs checked on construction."""

import numpy as np
import pytest

from rdsr_model.gvs.scene import PointWrench, Scene


def test_only_nonzero_loads_count():
    assert not Scene().has_loads
    assert not Scene(tip_wrench=[0] * 6).has_loads
    assert Scene(tip_wrench=[0, 0, 0, 0, 0, 1e-9]).has_tip_wrench
    assert Scene(gravity=[0, 0, -9.81]).has_gravity and not Scene().has_gravity
    assert Scene(point_wrenches=(PointWrench('module_1', 0.1, [1, 0, 0, 0, 0, 0]),)).has_loads


def test_changes_leave_the_original_alone():
    scene = Scene(gravity=[9.81, 0, 0])
    loaded = scene.with_changes(tip_wrench=[1, 2, 3, 0, 0, 0], tip_frame='tip')
    assert scene.tip_wrench is None and loaded.has_tip_wrench and loaded.tip_frame == 'tip'
    assert np.array_equal(loaded.gravity, scene.gravity)


def test_a_new_tip_wrench_is_checked_and_leaves_the_original_alone():
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[1, 0, 0, 0, 0, 0], rod_compliance=True)
    loaded = scene.with_tip_wrench([0, 2, 0, 0, 0, 0.1])
    assert np.array_equal(loaded.tip_wrench, [0, 2, 0, 0, 0, 0.1])
    assert loaded.rod_compliance is True and np.array_equal(loaded.gravity, scene.gravity)
    assert np.array_equal(scene.tip_wrench, [1, 0, 0, 0, 0, 0])
    assert scene.with_tip_wrench(None).tip_wrench is None
    with pytest.raises(ValueError, match='tip_wrench: expected 6 finite numbers'):
        scene.with_tip_wrench([0, np.nan, 0, 0, 0, 0])


def test_description_gravity(two_module, one_module):
    assert not Scene.from_description(two_module.description).has_gravity
    assert np.allclose(Scene.from_description(one_module.description).gravity, [0, 0, -9.81])


@pytest.mark.parametrize('kwargs, message', [
    (dict(gravity=[0, 0]), 'gravity: expected 3 finite numbers'),
    (dict(gravity=[0, 0, np.nan]), 'gravity: expected 3 finite numbers'),
    (dict(tip_wrench=[1, 2, 3]), 'tip_wrench: expected 6 finite numbers'),
    (dict(tip_wrench=[np.inf, 0, 0, 0, 0, 0]), 'tip_wrench: expected 6 finite numbers'),
    (dict(tip_frame='world'), "tip_frame: 'world'; accepted: base, tip"),
])
def test_bad_inputs_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Scene(**kwargs)
    with pytest.raises(ValueError, match='point_wrench.frame'):
        PointWrench('module_1', 0.1, [0] * 6, frame='world')
