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
The robot-description schema: every key of the YAML file, its unit, accepted values and meaning.

:mod:`.description` reads a file through these sections, so the reference that
``rdsr_model reference robot-description`` prints from them is the parser's own rules.
"""

from __future__ import annotations

import math

from ..maths.strain_basis import STRAIN_NAMES
from .yaml_config import Field, Section

QUATERNION_NORM_TOLERANCE = 1e-6    # |norm - 1| of an accepted orientation quaternion

ROBOT = Section(
    'robot',
    'The robot: its name, base pose and links.',
    (
        Field('name', 'text', 'name of the robot, shown in outputs', default='rdsr'),
        Field('base', 'mapping', 'pose of the base in the world frame', default={}),
        Field('links', 'list', 'the links, from the base to the tip: soft modules and rigid '
              'connectors; the first is soft'),
    ))

BASE = Section(
    'robot.base',
    'Pose of the base frame in the world frame, the frame of every output, of gravity and of '
    'base-axes loads. The backbone leaves the base along its +x axis; the identity keeps '
    'outputs in the backbone frame, and [0, 0.7071068, 0, 0.7071068] turns +x to -z for a '
    'robot hanging in a z-up frame (REP 103).',
    (
        Field('position', 'vector', 'position of the base', 'm', size=3,
              default=[0.0, 0.0, 0.0]),
        Field('orientation', 'vector', 'orientation of the base, quaternion x, y, z, w',
              size=4, default=[0.0, 0.0, 0.0, 1.0],
              rule=f'unit norm (within {QUATERNION_NORM_TOLERANCE:g})'),
    ))

LINK = Section(
    'robot.links[i]',
    'Every link.',
    (
        Field('name', 'text', 'name of the link; names outputs and selects it in --set',
              default='link_<i+1>'),
        Field('type', 'choice', 'a soft module or a rigid connector', choices=('soft', 'rigid')),
    ))

SOFT_LINK = Section(
    'robot.links[i] (type: soft)',
    'A soft module: an elastic tube, its rods and sensors, and the strains that model it. Its '
    'mappings are the sections robot.links[i].<key> below.',
    (
        Field('length', 'number', 'rest length of the module', 'm', 0.0, 100.0, low_open=True),
        Field('body', 'mapping', 'the elastic tube'),
        Field('rods', 'mapping', "the rods fixed at this module's distal end; absent: none",
              default=None),
        Field('sensors', 'mapping', 'the sensors on this module; absent: none', default=None),
        Field('strains', 'mapping', 'Legendre order of each modelled strain'),
        Field('discretization', 'mapping', 'how the module is integrated', default={}),
    ))

RIGID_LINK = Section(
    'robot.links[i] (type: rigid)',
    'A rigid connector between modules.',
    (
        Field('length', 'number', 'length along the backbone', 'm', 0.0, 100.0),
        Field('mass', 'number', 'mass, hung at its middle under gravity', 'kg', 0.0, 1e3,
              default=0.0),
    ))

BODY = Section(
    'robot.links[i].body',
    'The elastic tube of a soft module (linear elastic, isotropic).',
    (
        Field('youngs_modulus', 'number', "Young's modulus", 'Pa', 0.0, 1e12, low_open=True),
        Field('poisson_ratio', 'number', "Poisson's ratio (0.5: incompressible)", '', -1.0,
              0.5, low_open=True, default=0.5),
        Field('inner_radius', 'number', 'inner radius (0: a solid rod)', 'm', 0.0, 1.0,
              rule='below outer_radius'),
        Field('outer_radius', 'number', 'outer radius', 'm', 0.0, 1.0, low_open=True),
        Field('density', 'number', 'density, for gravity', 'kg/m^3', 0.0, 1e5),
    ))

RODS = Section(
    'robot.links[i].rods',
    "The rods fixed at the module's distal end, evenly spaced around it; each runs through "
    'every proximal module to the base, where it is pulled or pushed.',
    (
        Field('count', 'integer', 'number of rods', '', 1, 12),
        Field('offset_radius', 'number', 'distance of the rods from the backbone', 'm', 0.0,
              1.0, low_open=True,
              rule='within the body: [inner_radius + radius, outer_radius - radius]'),
        Field('angle_offset', 'number', 'angle of the first rod from the +y axis, toward +z; '
              'the k-th is at angle_offset + 2 pi k / count', 'rad', -2 * math.pi,
              2 * math.pi, default=0.0),
        Field('youngs_modulus', 'number', "Young's modulus of the rod material", 'Pa', 0.0,
              1e13, low_open=True),
        Field('poisson_ratio', 'number', "Poisson's ratio", '', -1.0, 0.5, low_open=True,
              default=0.33),
        Field('radius', 'number', 'rod radius', 'm', 0.0, 1.0, low_open=True,
              rule="at most the body's outer_radius"),
        Field('density', 'number', 'density, for gravity', 'kg/m^3', 0.0, 1e5, default=0.0),
        Field('rest_length', 'number', 'length of a rod from the base to its end when '
              'straight', 'm', 0.0, 100.0, low_open=True,
              rule="the lengths of the links from the base to this module's end, summed"),
        Field('actuated', 'boolean', 'commanded by the actuation stack; false: a passive rod '
              'held at its rest length', default=True),
    ))

SENSORS = Section(
    'robot.links[i].sensors',
    "The length sensors (PSS) on the module: one per rod and span, on the rod's angle.",
    (
        Field('radius', 'number', 'distance of the sensors from the backbone', 'm', 0.0, 1.0,
              rule="at most the body's outer_radius"),
        Field('spans', 'list', 'the [start, end] of each sensor along the module, from its '
              'proximal end', 'm', rule='0 <= start < end <= length; ordered and disjoint'),
    ))

STRAINS = Section(
    'robot.links[i].strains',
    'Legendre order of each strain the module models (order k: k + 1 coordinates); a strain '
    'absent is not modelled (held at rest). At least one. The --strains presets of the nodes '
    'and the CLI replace these.',
    tuple(Field(name, 'integer', meaning, '', 0, 12, default=None) for name, meaning in zip(
        STRAIN_NAMES,
        ('twist about the backbone', 'bending about the y axis', 'bending about the z axis',
         'stretch of the backbone', 'shear along y', 'shear along z')))
)

DISCRETIZATION = Section(
    'robot.links[i].discretization',
    'How the module is integrated.',
    (
        Field('intervals', 'integer', 'quadrature intervals along the module', '', 1, 200,
              default=4),
        Field('zanna_order', 'choice', 'order of the Magnus expansion of each interval',
              choices=(2, 4), default=4),
    ))

SCENE = Section(
    'scene',
    'The scene the robot is in.',
    (
        Field('gravity', 'vector', 'gravity in the world frame (zero: no gravity term)',
              'm/s^2', size=3, default=[0.0, 0.0, 0.0]),
    ))

SECTIONS = (ROBOT, BASE, LINK, SOFT_LINK, BODY, RODS, SENSORS, STRAINS, DISCRETIZATION,
            RIGID_LINK, SCENE)

NUMBERING = (
    'Modules are the soft links, in order from the base.',
    'Rods are rod_1, rod_2, ... in order of the module they end at, from the base, then of '
    'angle; a rod command lists the actuated ones in that order.',
    'Sensors are S1, S2, ... rod by rod in that order, and span by span from the base along '
    'each rod.',
    'Coordinates of the strains are named <module>.<strain>_<k>, e.g. module_1.bend_y_0.',
)
