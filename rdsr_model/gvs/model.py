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

"""The robot model built from a description: DOFs, stiffness, rods, sensors, trees."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..maths.quadrature import collocation_points, gauss_legendre
from ..maths.rotations import quaternion_to_matrix
from ..maths.strain_basis import StrainBasis
from .actuation import PathPoint, PathSet
from .description import RigidLink, RobotDescription, SoftLink
from .elasticity import body_stiffness, generalized_stiffness, rod_bending_stiffness
from .kinematics import StationTree, TreeBuilder

PATH_POINTS_PER_LINK = 8
PATH_POINTS_PER_SENSOR = 6


@dataclass(frozen=True)
class Rod:
    """A rod: fixed at the distal end of soft link ``link``, at ``offset`` in the section."""

    name: str
    link: int  # index of the soft link at whose distal end it is fixed
    angle: float
    offset: np.ndarray  # d_k in the cross-section frame
    actuated: bool


@dataclass(frozen=True)
class Sensor:
    """A PSS on soft link ``link`` over ``span`` (m), at ``offset`` in the section."""

    name: str
    link: int
    span: tuple[float, float]
    offset: np.ndarray
    rod: int  # index of the rod it lies along


class RobotModel:
    """Everything about the robot that does not depend on q or on the scene."""

    def __init__(self, description: RobotDescription):
        self.description = description
        self.links = description.links
        self.bases: dict[int, StrainBasis] = {}
        self.columns: dict[int, slice] = {}
        start = 0
        for i, link in enumerate(self.links):
            if isinstance(link, SoftLink):
                basis = StrainBasis.from_orders(link.length, link.strains)
                self.bases[i] = basis
                self.columns[i] = slice(start, start + basis.dof)
                start += basis.dof
        self.dof = start
        self.link_start = np.concatenate([[0.0], np.cumsum([link.length for link in self.links])])
        self.total_length = description.length
        self.base = np.eye(4)
        self.base[:3, :3] = quaternion_to_matrix(description.base_orientation)
        self.base[:3, 3] = description.base_position
        self.rods = self._make_rods()
        # EA of each rod (N): its axial stiffness, for rod compliance (``StaticsProblem``)
        self.rod_axial_stiffness = np.array([
            self.links[rod.link].rods.youngs_modulus * np.pi * self.links[rod.link].rods.radius**2
            for rod in self.rods])
        self.sensors = self._make_sensors()
        self.rod_paths = self._rod_paths()
        self.sensor_paths = self._sensor_paths()
        self.body_stiffness, self.rod_stiffness = self._stiffness()

    # -- bases ---------------------------------------------------------------
    def phi(self, link: int, x) -> np.ndarray:
        """Phi_xi at local abscissae of a soft link, in global columns: (P, 6, n)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        out = np.zeros((x.size, 6, self.dof))
        out[:, :, self.columns[link]] = self.bases[link].evaluate(x)
        return out

    def coordinate_names(self) -> list[str]:
        """Return the names of the coordinates of q, e.g. module_1.bend_y_0."""
        return [
            f'{self.links[i].name}.{name}'
            for i, basis in self.bases.items()
            for name in basis.coordinate_names()
        ]

    # -- rods and sensors ----------------------------------------------------
    def _make_rods(self) -> list[Rod]:
        rods = []
        for i, link in enumerate(self.links):
            if isinstance(link, SoftLink) and link.rods is not None:
                for k in range(link.rods.count):
                    angle = link.rods.angle_offset + 2.0 * np.pi * k / link.rods.count
                    offset = link.rods.offset_radius * np.array(
                        [0.0, np.cos(angle), np.sin(angle)]
                    )
                    rods.append(Rod(f'rod_{len(rods) + 1}', i, angle, offset, link.rods.actuated))
        return rods

    def _make_sensors(self) -> list[Sensor]:
        sensors = []
        for k, rod in enumerate(self.rods):
            link = self.links[rod.link]
            if link.sensors is None:
                continue
            offset = link.sensors.radius * np.array([0.0, np.cos(rod.angle), np.sin(rod.angle)])
            for span in link.sensors.spans:
                sensors.append(Sensor(f'S{len(sensors) + 1}', rod.link, span, offset, k))
        return sensors

    def rods_present(self, link: int) -> list[Rod]:
        """Rods running through a soft link: those fixed at it or at a distal link."""
        return [rod for rod in self.rods if rod.link >= link]

    def _rod_paths(self) -> PathSet:
        pieces, straight = [], []
        for rod in self.rods:
            path, rigid = [], 0.0
            for i in range(rod.link + 1):
                link = self.links[i]
                if isinstance(link, RigidLink):
                    rigid += link.length
                    continue
                x, w = gauss_legendre(0.0, link.length, PATH_POINTS_PER_LINK)
                path.append(PathPoint(self.phi(i, x), w, rod.offset))
            pieces.append(path)
            straight.append(rigid)
        return PathSet([rod.name for rod in self.rods], pieces, np.array(straight))

    def _sensor_paths(self) -> PathSet | None:
        if not self.sensors:
            return None
        pieces = []
        for sensor in self.sensors:
            x, w = gauss_legendre(*sensor.span, PATH_POINTS_PER_SENSOR)
            pieces.append([PathPoint(self.phi(sensor.link, x), w, sensor.offset)])
        return PathSet([s.name for s in self.sensors], pieces, np.zeros(len(self.sensors)))

    @property
    def sensor_rest_lengths(self) -> np.ndarray:
        """Return each sensor's length when straight (m)."""
        return np.array([s.span[1] - s.span[0] for s in self.sensors])

    # -- elasticity ----------------------------------------------------------
    def screw_stiffness(self, link: int, with_rods: bool = True) -> np.ndarray:
        """Sigma of a soft link (eq. 18), with the rods running through it."""
        desc = self.links[link]
        sigma = body_stiffness(desc.body)
        if with_rods:
            for rod in self.rods_present(link):
                sigma = sigma + rod_bending_stiffness(desc.body, self.links[rod.link].rods)
        return sigma

    def _stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        k_body = np.zeros((self.dof, self.dof))
        k_rods = np.zeros((self.dof, self.dof))
        for i in self.bases:
            phi, w = self._stiffness_quadrature(i)
            body = body_stiffness(self.links[i].body)
            k_body += generalized_stiffness(phi, w, body)
            k_rods += generalized_stiffness(phi, w, self.screw_stiffness(i) - body)
        return k_body, k_rods

    def _stiffness_quadrature(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """Return Phi at a soft link's Gauss points, exact for its K, and their weights."""
        basis = self.bases[link]
        x, w = gauss_legendre(0.0, basis.length, max(o for _, o in basis.orders) + 2)
        return self.phi(link, x), w

    def modulus_stiffness(self, link: int, with_rods: bool = True) -> np.ndarray:
        """
        Return dK/dE * E of one soft link's body modulus E: its share of K (eq. 13).

        K is linear in E (Sigma^1 is, and Sigma^3 - Sigma^2 of each rod through the link has
        -E in it, eq. 18), so a modulus scaled by s changes K by (s - 1) times this.
        """
        desc = self.links[link]
        sigma = body_stiffness(desc.body)
        if with_rods:
            limp = replace(desc.body, youngs_modulus=0.0)
            for rod in self.rods_present(link):
                rods = self.links[rod.link].rods
                sigma = sigma + rod_bending_stiffness(desc.body, rods) - rod_bending_stiffness(
                    limp, rods)
        return generalized_stiffness(*self._stiffness_quadrature(link), sigma)

    def line_density(self, link: int) -> float:
        """Mass per unit length of a soft link: body plus rods running through it."""
        body = self.links[link].body
        mass = body.density * np.pi * (body.outer_radius**2 - body.inner_radius**2)
        for rod in self.rods_present(link):
            rods = self.links[rod.link].rods
            mass += rods.density * np.pi * rods.radius**2
        return mass

    # -- kinematic trees -----------------------------------------------------
    def locate(self, s: float) -> tuple[int, float]:
        """Link index and local abscissa of a body arc-length coordinate s."""
        if not 0.0 <= s <= self.total_length + 1e-12:
            raise ValueError(f'arc length {s} outside [0, {self.total_length}] m')
        i = int(
            np.clip(np.searchsorted(self.link_start, s, side='right') - 1, 0, len(self.links) - 1)
        )
        return i, min(s - self.link_start[i], self.links[i].length)

    def build_tree(
        self, points: list[tuple[int, float]]
    ) -> tuple[StationTree, list[int], list[int]]:
        """
        Tree through every interval end, with branches to the requested points.

        Returns the tree, the station of each requested (link, X) point and the
        chain station at each link's distal end.
        """
        builder = TreeBuilder(self.dof)
        wanted: dict[int, list[tuple[float, int]]] = {}
        for k, (link, x) in enumerate(points):
            wanted.setdefault(link, []).append((x, k))
        result = [0] * len(points)
        link_end = []
        station = 0
        for i, link in enumerate(self.links):
            if isinstance(link, RigidLink):
                edges = np.array([0.0, link.length])
            else:
                edges = np.linspace(0.0, link.length, link.intervals + 1)
            starts = [station]
            for a, b in zip(edges[:-1], edges[1:]):
                station = self._step(builder, starts[-1], i, a, b - a)
                starts.append(station)
            for x, k in wanted.get(i, []):
                j = int(np.clip(np.searchsorted(edges, x, side='right') - 1, 0, edges.size - 2))
                if abs(x - edges[j]) <= 1e-12:
                    result[k] = starts[j]
                elif abs(x - edges[j + 1]) <= 1e-12:
                    result[k] = starts[j + 1]
                else:
                    result[k] = self._step(builder, starts[j], i, edges[j], x - edges[j])
            link_end.append(station)
        return builder.build(), result, link_end

    def _step(
        self, builder: TreeBuilder, parent: int, link: int, start: float, length: float
    ) -> int:
        desc = self.links[link]
        if isinstance(desc, RigidLink):
            zero = np.zeros((6, self.dof))
            return builder.step(parent, zero, zero, length, fourth_order=False)
        fourth = desc.zanna_order == 4
        x1, x2 = collocation_points(start, length, fourth)
        phi = self.phi(link, [x1, x2])
        return builder.step(parent, phi[0], phi[1], length, fourth_order=fourth)
