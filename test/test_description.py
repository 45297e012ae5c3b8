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

"""Robot description loading: defaults, overrides and errors that name the key."""

import copy

import numpy as np
import pytest
import yaml

from support import CONFIG
from rdsr_model.gvs import description_schema as schema
from rdsr_model.gvs.description import (
    ConfigError,
    apply_overrides,
    load_description,
    parse_description,
)


@pytest.fixture(scope='module')
def raw():
    return yaml.safe_load((CONFIG / 'rdsr_two_module.yaml').read_text())


def test_table_ii_values(two_module):
    links = two_module.links
    assert [link.name for link in links] == ['module_1', 'connector', 'module_2']
    assert links[0].length == 0.160 and links[1].length == 0.010
    assert links[0].body.youngs_modulus == 110e3 and links[0].body.poisson_ratio == 0.5
    assert links[0].rods.youngs_modulus == 1e10 and links[0].rods.radius == 0.00065
    assert [rod.name for rod in two_module.rods] == [f'rod_{i}' for i in range(1, 7)]
    assert np.isclose(two_module.rods[3].angle - two_module.rods[0].angle, np.pi / 3)
    assert np.allclose(two_module.rod_paths.rest, [0.16] * 3 + [0.33] * 3)
    assert [s.name for s in two_module.sensors] == [f'S{i}' for i in range(1, 19)]
    assert two_module.sensors[0].span == (0.003, 0.053) and two_module.sensors[17].span == (
        0.107,
        0.157,
    )
    assert two_module.dof == 18


def test_one_module_rods_are_free(one_module):
    assert [rod.actuated for rod in one_module.rods] == [False] * 3


def mutate(raw, dotted, value):
    return apply_overrides(raw, [f'{dotted}={value}'])


@pytest.mark.parametrize(
    'dotted, value, message',
    [
        (
            'robot.links.module_1.length',
            '-0.1',
            r'robot.links\[0\].length: -0.1 outside the accepted range',
        ),
        ('robot.links.module_1.length', 'abc', r'robot.links\[0\].length: expected a number'),
        (
            'robot.links.module_1.body.outer_radius',
            '0.01',
            r'inner_radius.*must be below outer_radius',
        ),
        (
            'robot.links.module_1.rods.offset_radius',
            '0.0205',
            r'rods.offset_radius.*outside the body.*accepted range',
        ),
        (
            'robot.links.module_1.sensors.spans',
            '[[0.003, 0.06], [0.055, 0.105]]',
            r'spans\[1\].*overlaps',
        ),
        (
            'robot.links.module_1.sensors.spans',
            '[[0.003, 0.2]]',
            r'spans\[0\].*0 <= start < end <= 0.16',
        ),
        (
            'robot.links.module_1.strains',
            '{bend_x: 2}',
            r'strains.bend_x: unknown key; did you mean .*strains.bend_z\?',
        ),
        (
            'robot.links.module_1.strains',
            '{bend_y: -1}',
            r'strains.bend_y: -1 outside the accepted range',
        ),
        (
            'robot.links.module_1.discretization.zanna_order',
            '3',
            r'zanna_order: 3; accepted values 2 or 4',
        ),
        ('robot.links.module_1.rods.actuated', 'maybe', r'rods.actuated: expected true or false'),
        (
            'robot.links.module_2.rods.rest_length',
            '0.32',
            r'links\[2\].rods.rest_length.*accepted value 0.33',
        ),
        ('robot.base.orientation', '[0, 0, 0, 2]', r'orientation: quaternion norm'),
        ('scene.gravity', '[0, 0]', r'scene.gravity: expected a list of 3 numbers'),
    ],
)
def test_bad_values_name_the_key_and_the_range(raw, dotted, value, message):
    with pytest.raises(ConfigError, match=message):
        parse_description(mutate(raw, dotted, value))


def test_missing_key_is_named(raw):
    data = copy.deepcopy(raw)
    del data['robot']['links'][2]['body']['youngs_modulus']
    with pytest.raises(
        ConfigError, match=r'robot.links\[2\].body.youngs_modulus: missing required key'
    ):
        parse_description(data)


def test_a_misspelt_key_is_named_with_the_key_it_replaces(raw):
    """A typo in a file: the required key reported missing, the typo beside it."""
    data = copy.deepcopy(raw)
    rods = data['robot']['links'][0]['rods']
    rods['offset_radus'] = rods.pop('offset_radius')
    with pytest.raises(ConfigError, match=(
            r'robot.links\[0\].rods.offset_radius: missing required key; '
            r'robot.links\[0\].rods.offset_radus is no key: a typo of offset_radius\?$')):
        parse_description(data)
    rods['offset_radius'] = rods.pop('offset_radus')
    rods['desnity'] = 1.0       # beside the key it is near: unknown, named with it
    with pytest.raises(ConfigError, match=r'rods.desnity: unknown key; did you mean '
                                          r'robot.links\[0\].rods.density\?'):
        parse_description(data)


def test_overrides_by_index_and_by_name(raw):
    a = parse_description(mutate(raw, 'robot.links.0.body.density', '1200'))
    b = parse_description(mutate(raw, 'robot.links.module_1.body.density', '1200'))
    assert a.links[0].body.density == b.links[0].body.density == 1200.0
    with pytest.raises(ConfigError, match='no list item'):
        mutate(raw, 'robot.links.module_9.body.density', '1')


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        load_description(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('robot: [unclosed')
    with pytest.raises(ConfigError, match='invalid YAML'):
        load_description(bad)


# Where each section of the schema is in the bundled two-module robot.
SECTION_IN_BUNDLED = {
    'robot': 'robot', 'robot.base': 'robot.base', 'robot.links[i]': 'robot.links.module_1',
    'robot.links[i] (type: soft)': 'robot.links.module_1',
    'robot.links[i].body': 'robot.links.module_1.body',
    'robot.links[i].rods': 'robot.links.module_1.rods',
    'robot.links[i].sensors': 'robot.links.module_1.sensors',
    'robot.links[i].strains': 'robot.links.module_1.strains',
    'robot.links[i].discretization': 'robot.links.module_1.discretization',
    'robot.links[i] (type: rigid)': 'robot.links.connector', 'scene': 'scene',
}
BOUNDED = [(section, field) for section in schema.SECTIONS for field in section.fields
           if field.kind in ('number', 'integer')]
DEFAULTED = [(section, field) for section in schema.SECTIONS for field in section.fields
             if field.kind in ('number', 'integer', 'boolean', 'vector', 'choice')
             and not field.required and field.default is not None]


def mapping_at(data, dotted):
    """Return the mapping at a dotted path of a description, list items by name."""
    node = data
    for part in dotted.split('.'):
        node = node[part] if isinstance(node, dict) else next(
            item for item in node if item.get('name') == part)
    return node


def test_every_section_of_the_schema_is_in_the_bundled_robot():
    assert set(SECTION_IN_BUNDLED) == {section.path for section in schema.SECTIONS}


@pytest.mark.parametrize('section, field', BOUNDED, ids=lambda v: getattr(v, 'path', None)
                         or getattr(v, 'name', None))
def test_the_parser_enforces_each_range_of_the_schema(raw, section, field):
    """The reference's range is the parser's: just past either end is refused, naming the key."""
    where = SECTION_IN_BUNDLED[section.path]
    beyond_low = field.low if field.low_open else field.low - 1
    for value in (field.high + max(1.0, abs(field.high)), beyond_low):
        data = copy.deepcopy(raw)
        mapping_at(data, where)[field.name] = int(value) if field.kind == 'integer' else value
        with pytest.raises(ConfigError, match=rf'\.{field.name}: .*outside the accepted range'):
            parse_description(data)


@pytest.mark.parametrize('section, field', DEFAULTED, ids=lambda v: getattr(v, 'path', None)
                         or getattr(v, 'name', None))
def test_a_key_left_out_takes_the_schemas_default(raw, section, field):
    where = SECTION_IN_BUNDLED[section.path]
    left_out, given = copy.deepcopy(raw), copy.deepcopy(raw)
    mapping_at(left_out, where).pop(field.name, None)
    mapping_at(given, where)[field.name] = field.default
    assert repr(parse_description(left_out)) == repr(parse_description(given))
