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

"""Robot description: YAML loading and validation (SI units, angles in rad)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..maths.rotations import matrix_to_quaternion, quaternion_to_matrix
from ..maths.strain_basis import STRAIN_NAMES
from .description_schema import (BASE, BODY, DISCRETIZATION, LINK, QUATERNION_NORM_TOLERANCE,
                                 RIGID_LINK, ROBOT, RODS, SCENE, SENSORS, SOFT_LINK, STRAINS)
from .yaml_config import ConfigError, Reader, parse_yaml, read_yaml


@dataclass(frozen=True)
class Body:
    """The elastic tube of a soft link (SI units)."""

    youngs_modulus: float
    poisson_ratio: float
    inner_radius: float
    outer_radius: float
    density: float


@dataclass(frozen=True)
class RodSet:
    """
    Rods of one soft link.

    They are fixed at its distal end and run through every proximal link to the base.
    """

    count: int
    offset_radius: float
    angle_offset: float
    youngs_modulus: float
    poisson_ratio: float
    radius: float
    density: float
    rest_length: float
    actuated: bool


@dataclass(frozen=True)
class SensorSet:
    """The PSS of a soft link: their radius and their [start, end] spans along it (m)."""

    radius: float
    spans: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class SoftLink:
    """A soft module: body, rods, sensors, strain orders and discretization."""

    name: str
    length: float
    body: Body
    rods: RodSet | None
    sensors: SensorSet | None
    strains: dict[str, int]
    intervals: int
    zanna_order: int


@dataclass(frozen=True)
class RigidLink:
    """A rigid connector between soft links (length in m, mass in kg)."""

    name: str
    length: float
    mass: float


@dataclass(frozen=True)
class RobotDescription:
    """A validated robot description: base pose, links in order from the base, gravity."""

    name: str
    base_position: np.ndarray
    base_orientation: np.ndarray  # quaternion x, y, z, w
    links: tuple[SoftLink | RigidLink, ...]
    gravity: np.ndarray

    @property
    def length(self) -> float:
        """Return the length of the body from the base to the tip (m), when straight."""
        return float(sum(link.length for link in self.links))

    @property
    def soft_links(self) -> list[SoftLink]:
        """Return the soft links in order from the base."""
        return [link for link in self.links if isinstance(link, SoftLink)]


def _body(r: Reader) -> Body:
    body = Body(**BODY.read(r))
    if body.inner_radius >= body.outer_radius:
        raise ConfigError(
            f'{r.key("inner_radius")}: {body.inner_radius} must be below outer_radius '
            f'{body.outer_radius}, range [0, {body.outer_radius})'
        )
    r.reject_unknown()
    return body


def _within(r: Reader, name: str, value: float, low: float, high: float, why: str) -> None:
    if not low <= value <= high:
        raise ConfigError(
            f'{r.key(name)}: {value} {why}; accepted range [{low:.6g}, {high:.6g}] m')


def _rods(r: Reader, body: Body) -> RodSet:
    rods = RodSet(**RODS.read(r))
    _within(r, 'radius', rods.radius, 0.0, body.outer_radius, 'is above the body\'s outer_radius')
    _within(r, 'offset_radius', rods.offset_radius, body.inner_radius + rods.radius,
            body.outer_radius - rods.radius, 'puts the rod outside the body')
    r.reject_unknown()
    return rods


def _sensors(r: Reader, body: Body, length: float) -> SensorSet:
    radius = SENSORS['radius'].read(r)
    _within(r, 'radius', radius, 0.0, body.outer_radius, 'is above the body\'s outer_radius')
    spans = r.get('spans')
    if not isinstance(spans, list) or not spans:
        raise ConfigError(f'{r.key("spans")}: expected a list of [start, end] pairs in m')
    parsed = []
    for i, span in enumerate(spans):
        key = f'{r.key("spans")}[{i}]'
        if (
            not isinstance(span, list)
            or len(span) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in span)
        ):
            raise ConfigError(f'{key}: expected [start, end] in m, got {span!r}')
        start, end = float(span[0]), float(span[1])
        if not 0.0 <= start < end <= length:
            raise ConfigError(
                f'{key}: [{start}, {end}] must satisfy 0 <= start < end <= {length}'
            )
        if parsed and start < parsed[-1][1]:
            raise ConfigError(
                f'{key}: [{start}, {end}] overlaps the previous span ending at {parsed[-1][1]}; '
                f'spans must be ordered and disjoint'
            )
        parsed.append((start, end))
    r.reject_unknown()
    return SensorSet(radius=radius, spans=tuple(parsed))


def _strains(r: Reader) -> dict[str, int]:
    strains = r.get('strains')
    if not isinstance(strains, dict) or not strains:
        raise ConfigError(
            f'{r.key("strains")}: expected a mapping strain name -> Legendre order'
        )
    sr = Reader(strains, r.key('strains'))
    orders = {name: order for name, order in STRAINS.read(sr).items() if order is not None}
    sr.reject_unknown()
    return orders


def _soft_link(r: Reader, name: str) -> SoftLink:
    length = SOFT_LINK['length'].read(r)
    body = _body(r.child('body'))
    rods = _rods(r.child('rods'), body) if r.get('rods', None) is not None else None
    sensors = (
        _sensors(r.child('sensors'), body, length) if r.get('sensors', None) is not None else None
    )
    disc = Reader(r.get('discretization', {}), r.key('discretization'))
    link = SoftLink(name=name, length=length, body=body, rods=rods, sensors=sensors,
                    strains=_strains(r), **DISCRETIZATION.read(disc))
    disc.reject_unknown()
    r.reject_unknown()
    return link


def parse_description(data: dict) -> RobotDescription:
    """Validate a description mapping (the YAML document), key by key as :data:`SECTIONS`."""
    top = Reader(data, '')
    robot = top.child('robot')
    base = Reader(robot.get('base', {}), robot.key('base'))
    pose = BASE.read(base)
    norm = np.linalg.norm(pose['orientation'])
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ConfigError(f'{base.key("orientation")}: quaternion norm {norm:.6g}, must be 1')
    raw_links = robot.get('links')
    if not isinstance(raw_links, list) or not raw_links:
        raise ConfigError(f'{robot.key("links")}: expected a non-empty list of links')
    links: list[SoftLink | RigidLink] = []
    for i, raw in enumerate(raw_links):
        r = Reader(raw, f'{robot.key("links")}[{i}]')
        name = r.get('name', f'link_{i + 1}')
        if LINK['type'].read(r) == 'soft':
            links.append(_soft_link(r, str(name)))
        else:
            links.append(RigidLink(str(name), **RIGID_LINK.read(r)))
        r.reject_unknown()
    if isinstance(links[0], RigidLink):
        raise ConfigError(f'{robot.key("links")}[0].type: the first link must be soft')
    _check_rod_lengths(links, robot.key('links'))
    scene = Reader(top.get('scene', {}), 'scene')
    description = RobotDescription(
        name=ROBOT['name'].read(robot),
        base_position=pose['position'],
        base_orientation=pose['orientation'] / norm,
        links=tuple(links),
        gravity=SCENE['gravity'].read(scene),
    )
    for reader in (top, robot, base, scene):
        reader.reject_unknown()
    return description


def _check_rod_lengths(links: list, key: str) -> None:
    """Check that a rod's rest length is the straight length of the links it crosses."""
    span = 0.0
    for i, link in enumerate(links):
        span += link.length
        if isinstance(link, SoftLink) and link.rods is not None:
            if abs(link.rods.rest_length - span) > 1e-6:
                raise ConfigError(
                    f'{key}[{i}].rods.rest_length: {link.rods.rest_length} m, but the rods cross '
                    f'{span:.6g} m of straight links from the base; accepted value {span:.6g} m'
                )


def _set_dotted(data: dict, dotted: str, value: Any) -> None:
    """Set ``a.b.c`` in nested data; list items by index or by their ``name``."""
    parts = dotted.split('.')
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = '.'.join(parts[: depth + 1])
        if isinstance(node, list):
            names = [item.get('name') if isinstance(item, dict) else None for item in node]
            if part.isdigit() and int(part) < len(node):
                index = int(part)
            elif part in names:
                index = names.index(part)
            else:
                raise ConfigError(f'{where}: no list item with that index or name')
            if last:
                node[index] = value
            else:
                node = node[index]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if part not in node:
                    node[part] = {}
                node = node[part]
        else:
            raise ConfigError(f'{where}: cannot descend into a {type(node).__name__}')


def with_discretization(description: RobotDescription, strains: dict[str, int], intervals: int,
                        zanna_order: int) -> RobotDescription:
    """
    Return the description with every soft link's strain orders and discretization replaced.

    ``strains`` maps strain names to Legendre orders (the strains absent are not modelled).
    """
    unknown = sorted(set(strains) - set(STRAIN_NAMES))
    if unknown:
        raise ConfigError(f'strains: unknown {unknown}; accepted: {", ".join(STRAIN_NAMES)}')
    if zanna_order not in (2, 4):
        raise ConfigError(f'zanna_order: {zanna_order}; accepted values 2 or 4')
    orders = {name: int(strains[name]) for name in STRAIN_NAMES if name in strains}
    links = tuple(replace(link, strains=dict(orders), intervals=intervals,
                          zanna_order=zanna_order) if isinstance(link, SoftLink) else link
                  for link in description.links)
    return replace(description, links=links)


def with_body_scaled(description: RobotDescription, modulus: float = 1.0,
                     density: float = 1.0) -> RobotDescription:
    """Return the description with each soft body's Young's modulus and density scaled."""
    if modulus == density == 1.0:
        return description
    links = tuple(
        replace(link, body=replace(link.body, youngs_modulus=modulus * link.body.youngs_modulus,
                                   density=density * link.body.density))
        if isinstance(link, SoftLink) else link for link in description.links)
    return replace(description, links=links)


def mounted(description: RobotDescription, orientation) -> RobotDescription:
    """
    Return the description with its base turned by ``orientation`` (quaternion x, y, z, w).

    The base pose becomes the mount's rotation composed with the described one, so the outputs,
    gravity and base-axes loads are in the mount's frame.
    """
    if list(orientation) == [0.0, 0.0, 0.0, 1.0]:
        return description
    turn = quaternion_to_matrix(np.asarray(orientation, dtype=float)
                                / np.linalg.norm(orientation))
    rotation = turn @ quaternion_to_matrix(description.base_orientation)
    return replace(description, base_position=turn @ description.base_position,
                   base_orientation=matrix_to_quaternion(rotation))


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``dotted.key=value`` overrides; values are parsed as YAML scalars."""
    data = copy.deepcopy(data)
    for item in overrides:
        if '=' not in item:
            raise ConfigError(f'--set {item!r}: expected dotted.key=value')
        key, text = item.split('=', 1)
        _set_dotted(data, key.strip(), parse_yaml(text, f'--set {key.strip()}'))
    return data


def load_description(path: str | Path, overrides: list[str] | None = None) -> RobotDescription:
    """Load and validate a robot description YAML file."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        got = 'an empty file' if data is None else f'a {type(data).__name__}'
        raise ConfigError(f'{path}: expected a robot description (a mapping with robot: and '
                          f'scene:), got {got}')
    return parse_description(apply_overrides(data, overrides or []))
