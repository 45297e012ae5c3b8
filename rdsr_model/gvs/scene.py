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

"""Scenes: which effects a solve includes, and the loads' values."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .description import RobotDescription

FRAMES = ('base', 'tip')


def _wrench(value, name: str) -> np.ndarray | None:
    if value is None:
        return None
    out = np.asarray(value, dtype=float).reshape(-1)
    if out.size != 6 or not np.all(np.isfinite(out)):
        raise ValueError(
            f'{name}: expected 6 finite numbers fx, fy, fz, mx, my, mz (N, N m), got {value!r}'
        )
    return out


@dataclass(frozen=True)
class PointWrench:
    """
    A wrench at local abscissa ``position`` (m) of link ``link`` (its name).

    ``wrench`` is fx, fy, fz, mx, my, mz (as geometry_msgs/Wrench), in base-frame
    axes (dead load) when frame is 'base', in the local cross-section frame
    (follower load) when frame is 'tip'.
    """

    link: str
    position: float
    wrench: np.ndarray
    frame: str = 'base'

    def __post_init__(self):
        object.__setattr__(self, 'wrench', _wrench(self.wrench, 'point_wrench.wrench'))
        if self.frame not in FRAMES:
            raise ValueError(f'point_wrench.frame: {self.frame!r}; accepted: {", ".join(FRAMES)}')


ROD_COMPLIANCE = {'auto': None, 'on': True, 'off': False}    # a setting's Scene.rod_compliance


@dataclass(frozen=True)
class Scene:
    """
    Effects of a solve. Zero or absent loads are not simulated at all.

    gravity: m/s^2 in base-frame axes. tip_wrench: fx, fy, fz, mx, my, mz at
    the tip, in base-frame axes (dead) or tip-frame axes (follower).
    rod_stiffness: add the rods' own bending/torsion to Sigma (eq. 18).
    rod_actuation: rods are length-controlled with unknown force; when false
    every rod is free (stiffness only, zero force).
    rod_compliance: each actuated rod an axial spring (EA) between its command and its
    path, l(q) = l_cmd (1 + u / EA); None: where the rods' lengths are dependent (then
    inextensible rods leave their forces undetermined), else not (``StaticsProblem``), and
    a ``StrainSelector`` makes them springs where their stretch matters.
    """

    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tip_wrench: np.ndarray | None = None
    tip_frame: str = 'base'
    point_wrenches: tuple[PointWrench, ...] = ()
    rod_stiffness: bool = True
    rod_actuation: bool = True
    rod_compliance: bool | None = None

    def __post_init__(self):
        gravity = np.asarray(self.gravity, dtype=float).reshape(-1)
        if gravity.size != 3 or not np.all(np.isfinite(gravity)):
            raise ValueError(f'gravity: expected 3 finite numbers (m/s^2), got {self.gravity!r}')
        object.__setattr__(self, 'gravity', gravity)
        object.__setattr__(self, 'tip_wrench', _wrench(self.tip_wrench, 'tip_wrench'))
        object.__setattr__(self, 'point_wrenches', tuple(self.point_wrenches))
        if self.tip_frame not in FRAMES:
            raise ValueError(f'tip_frame: {self.tip_frame!r}; accepted: {", ".join(FRAMES)}')

    @classmethod
    def from_description(cls, description: RobotDescription, **changes) -> 'Scene':
        """Return the description's scene (its gravity), with ``changes``."""
        return cls(gravity=description.gravity, **changes)

    @property
    def has_gravity(self) -> bool:
        """Return whether gravity acts (a non-zero vector)."""
        return bool(np.any(self.gravity != 0.0))

    @property
    def has_tip_wrench(self) -> bool:
        """Return whether a non-zero tip wrench acts."""
        return self.tip_wrench is not None and bool(np.any(self.tip_wrench != 0.0))

    @property
    def has_loads(self) -> bool:
        """Return whether any load acts (then kinematics are needed)."""
        return self.has_gravity or self.has_tip_wrench or bool(self.point_wrenches)

    def with_changes(self, **changes) -> 'Scene':
        """Return a copy with ``changes``."""
        return replace(self, **changes)

    def with_tip_wrench(self, wrench) -> 'Scene':
        """Return a copy with another tip wrench (checked): ``with_changes``, a tenth the time."""
        scene = object.__new__(type(self))
        scene.__dict__.update(self.__dict__, tip_wrench=_wrench(wrench, 'tip_wrench'))
        return scene
