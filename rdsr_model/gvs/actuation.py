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
Path lengths of rods and sensors, and their derivatives, eqs. (10), (14), (16)-(17).

A path at offset d from the backbone has length l = integral |nu + omega x d| dX
over its span. With xi = Phi q + xi*, the integrand's argument is affine in q:
v = A q + v*, A = Phi_nu - d~ Phi_omega, v* = (1, 0, 0). So l(q), B = dl/dq and
the Hessian need the strain only, and every quadrature point is independent:
they are evaluated all at once, link by link.

With numba, l, dl/dq and the Hessian run on the compiled kernels of
``actuation_numba`` (point by point on the link's columns, the Hessian by location); the
numpy code below stays the reference and the fallback. ``kinematics.use_compiled``
switches both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import kinematics
from ..maths.lie import skew


def _load_kernels():
    """Return the compiled (lengths, lengths and Jacobian, Hessian) kernels, or None."""
    try:
        from .actuation_numba import (
            force_hessian_kernel, lengths_and_jacobian_kernel, lengths_kernel)
    except ImportError:
        return None
    return lengths_kernel, lengths_and_jacobian_kernel, force_hessian_kernel


_KERNELS = _load_kernels()


def _compiled() -> bool:
    """Return whether the compiled path kernels are to be used now (``kinematics``' switch)."""
    return _KERNELS is not None and kinematics.using_compiled()


def _vector(values, size: int, name: str, copy: bool = False) -> np.ndarray:
    """Return values as a contiguous float (size,) array (a copy if asked), else raise."""
    out = np.array(values, dtype=float) if copy else np.ascontiguousarray(values, dtype=float)
    if out.shape != (size,):        # the kernels do not check bounds
        raise ValueError(f'{name}: shape {out.shape}; expected ({size},)')
    return out


@dataclass(frozen=True)
class PathPoint:
    """Quadrature points of one path piece on one link."""

    phi: np.ndarray  # (P, 6, n) strain basis at the points
    weights: np.ndarray  # (P,)
    offset: np.ndarray  # (3,) d in the cross-section frame


DENSE_HESSIAN = 50_000   # points x n^2 below which one dense Hessian block is cheaper
DENSE_TANGENTS = 20_000  # points x n below which A q and A^T t are cheaper dense
#                          (both: numpy's call overhead against the flops saved)


class _Block(NamedTuple):
    """The points start:stop, whose strain basis is nonzero in columns lo:hi of q only."""

    start: int
    stop: int
    lo: int
    hi: int
    a: np.ndarray          # (stop - start, 3, hi - lo)
    ata: np.ndarray        # (stop - start, (hi - lo)^2): A^T A per point, flattened
    paths: np.ndarray      # the paths with points here, and where each one's points start
    path_starts: np.ndarray


class PathSet:
    """
    Lengths of a set of paths (rods or sensors) as functions of q.

    A point's A lives on its link's coordinates alone, so the Hessian of the rod work is
    block diagonal by link: it is assembled block by block (the points sorted by link and
    path), at a cost of the points times the square of one link's coordinates, not of all
    of them. On large sets (many modules) A q and dl/dq are assembled by block too.

    The compiled kernels go point by point on the point's link's columns, at any size; the
    Hessian sums the points of a location (one link, one abscissa) first. They keep |v| and
    t per point in one buffer of the set, which every length call overwrites; the cache of
    ``lengths_and_jacobian`` holds its q and refers to the buffer, and ``force_hessian``
    refills the buffer from that q if a later call overwrote it. One buffer a set: not for
    concurrent calls from several threads.
    """

    def __init__(
        self, names: list[str], pieces: list[list[PathPoint]], straight_lengths: np.ndarray
    ):
        self.names = list(names)
        a_rows, weights, index, columns, phi, offsets = [], [], [], [], [], []
        for k, path in enumerate(pieces):
            for piece in path:
                a = piece.phi[:, 3:, :] - skew(piece.offset) @ piece.phi[:, :3, :]
                used = np.flatnonzero(np.any(a != 0.0, axis=(0, 1)))
                lo, hi = (int(used[0]), int(used[-1]) + 1) if used.size else (0, 0)
                a_rows.append(a)
                phi.append(piece.phi)
                offsets.append(np.tile(piece.offset, (piece.weights.size, 1)))
                weights.append(piece.weights)
                index.append(np.full(piece.weights.size, k))
                columns += [(lo, hi)] * piece.weights.size
        links: list[list[int]] = []             # overlapping column ranges joined
        for lo, hi in sorted(set(columns)):
            if links and lo < links[-1][1]:
                links[-1][1] = max(links[-1][1], hi)
            else:
                links.append([lo, hi])
        n = a_rows[0].shape[2]
        merged = [[0, n]] if len(columns) * n * n < DENSE_HESSIAN else links
        self.blocked = len(columns) * n >= DENSE_TANGENTS
        block_of, link_of = (np.array([next(i for i, (lo, hi) in enumerate(ranges)
                                            if lo <= c_lo and c_hi <= hi)
                                       for c_lo, c_hi in columns]) for ranges in (merged, links))
        index = np.concatenate(index)
        order = np.lexsort((index, block_of))       # by block, then path: contiguous runs
        self.a = a = np.concatenate(a_rows)[order]  # (P, 3, n)
        self.dof = n
        self.weights = np.concatenate(weights)[order]  # (P,)
        self.index = index[order]  # (P,)
        self.straight = np.asarray(straight_lengths, float)  # rigid parts, (npaths,)
        self.selector = np.zeros((len(names), self.weights.size))
        self.selector[self.index, np.arange(self.weights.size)] = self.weights
        self.blocks = []
        stops = np.cumsum(np.bincount(block_of, minlength=len(merged)))
        for (lo, hi), start, stop in zip(merged, np.concatenate([[0], stops[:-1]]), stops):
            part = np.ascontiguousarray(a[start:stop, :, lo:hi])
            paths, path_starts = np.unique(self.index[start:stop], return_index=True)
            self.blocks.append(_Block(int(start), int(stop), lo, hi, part, np.einsum(
                'pia,pib->pab', part, part).reshape(stop - start, -1), paths, path_starts))
        self._pack(np.array(links)[link_of[order]], np.concatenate(phi)[order],
                   np.concatenate(offsets)[order])
        self.rest = self.selector @ self._tangents(np.zeros(self.dof))[1] + self.straight
        # the numpy sum: the compiled l(q) is rest + sum w (|v| - 1), exact at q = 0

    def _pack(self, link_columns: np.ndarray, phi: np.ndarray, offsets: np.ndarray) -> None:
        """
        Lay out the compiled kernels' arguments (see actuation_numba), or None for numpy only.

        Per point, in the numpy order: its link's columns (P, 2), Phi (P, 6, n) and d (P, 3).
        Numpy only if a coordinate moves several strains (the compiled Hessian needs one).
        """
        self._arguments, self._calls = None, 0  # compiled length calls, each filling _scratch
        if np.count_nonzero(phi, axis=1).max() > 1:
            return
        size = self.weights.size
        lo, width = link_columns[:, 0], link_columns[:, 1] - link_columns[:, 0]
        rows, w = (3 if np.any(self.a[:, 1:] != 0.0) else 1), int(width.max())
        a, modes = np.zeros((size, rows, w)), np.zeros((size, w))
        for c_lo, c_hi in np.unique(link_columns, axis=0):
            at = lo == c_lo
            a[at, :, :c_hi - c_lo] = self.a[at, :rows, c_lo:c_hi]
            modes[at, :c_hi - c_lo] = phi[at][:, :, c_lo:c_hi].sum(axis=1)  # the one nonzero
        # locations: a link's points with the same Phi; the points sorted by link, location, path
        location = np.unique(np.column_stack([lo, modes]), axis=0, return_inverse=True)[1]
        order = np.lexsort((self.index, location.ravel()))
        last = np.append(np.diff(location.ravel()[order]) != 0, True)
        self._points = np.column_stack([self.index[order], lo[order], width[order],
                                        last]).astype(np.int64)
        self._table = np.concatenate([self.weights[:, None], a.reshape(size, -1), offsets,
                                      modes], axis=1)[order]
        self._scratch = np.zeros((size, 4))
        self._strain_of = np.argmax(np.any(phi != 0.0, axis=0), axis=0).astype(np.int64)
        self._rows, self._width = rows, w
        self._arguments = self._points, self._table, rows, w, self._scratch

    def compiled_layout(self) -> tuple | None:
        """
        Return the compiled kernels' arguments, with a buffer of the caller's own, and rest.

        (points, table, rows, width, scratch, rest, strain_of), as ``actuation_numba`` takes
        them, for a kernel that calls them itself (statics_numba); None if the set is numpy
        only.
        """
        if self._arguments is None:
            return None
        return (self._points, self._table, self._rows, self._width,
                np.zeros_like(self._scratch), self.rest, self._strain_of)

    def _tangents(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.blocked:
            v = np.empty((self.weights.size, 3))
            for b in self.blocks:
                v[b.start:b.stop] = b.a @ q[b.lo:b.hi]
        else:
            v = self.a @ q
        v[:, 0] += 1.0
        norm = np.sqrt(np.einsum('pi,pi->p', v, v))
        return v, norm

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """l(q) (eq. 16-17 in total-length form)."""
        if self._arguments is not None and _compiled():
            self._calls += 1
            lengths = np.zeros(self.straight.size)
            _KERNELS[0](_vector(q, self.dof, 'q'), *self._arguments, self.rest, lengths)
            return lengths
        _, norm = self._tangents(q)
        return self.selector @ norm + self.straight

    def _compiled_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return fresh l and dl/dq from the compiled kernel; fill the buffer."""
        self._calls += 1
        lengths, jacobian = np.zeros(self.straight.size), np.zeros((self.straight.size, self.dof))
        _KERNELS[1](q, *self._arguments, self.rest, lengths, jacobian)
        return lengths, jacobian

    def lengths_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """
        l(q) and dl/dq = B(q)^T, with B = integral Phi_xi^T Phi_a dX (eq. 14), and a cache.

        l and dl/dq are fresh arrays; the cache is for ``force_hessian`` at the same q.
        """
        if self._arguments is not None and _compiled():
            q = _vector(q, self.dof, 'q', copy=True)       # the cache keeps it
            lengths, jacobian = self._compiled_jacobian(q)
            return lengths, jacobian, {'q': q, 'scratch': self._scratch, 'call': self._calls}
        v, norm = self._tangents(q)
        t = v / norm[:, None]
        lengths = self.selector @ norm + self.straight
        if not self.blocked:
            at_t = (t[:, None, :] @ self.a)[:, 0, :]  # A^T t per point
            return lengths, self.selector @ at_t, {'norm': norm, 'at_t': at_t}
        jacobian = np.zeros((self.selector.shape[0], self.dof))
        at_t = []
        for b in self.blocks:
            block = (t[b.start:b.stop, None, :] @ b.a)[:, 0, :]
            weighted = block * self.weights[b.start:b.stop, None]
            jacobian[b.paths, b.lo:b.hi] += np.add.reduceat(weighted, b.path_starts, axis=0)
            at_t.append(block)
        return lengths, jacobian, {'norm': norm, 'at_t': at_t}

    def force_hessian(self, forces: np.ndarray, cache: dict) -> np.ndarray:
        """sum_k u_k d^2 l_k / dq^2 = d(B u)/dq, using dt/dv = (I - t t^T) / |v|."""
        if 'call' in cache:         # from the compiled kernel
            if cache['scratch'] is not self._scratch or cache['call'] != self._calls:
                self._compiled_jacobian(cache['q'])        # the buffer was overwritten since
            hessian = np.zeros((self.dof, self.dof))
            _KERNELS[2](_vector(forces, len(self.names), 'forces'), *self._arguments,
                        self._strain_of, hessian)
            return hessian
        c_all = forces[self.index] * self.weights / cache['norm']
        hessian = np.zeros((self.dof, self.dof))
        parts = cache['at_t'] if self.blocked else [
            cache['at_t'][b.start:b.stop, b.lo:b.hi] for b in self.blocks]     # by link
        for b, at_t in zip(self.blocks, parts):
            c, m = c_all[b.start:b.stop], b.hi - b.lo
            hessian[b.lo:b.hi, b.lo:b.hi] += (c @ b.ata).reshape(m, m) - (at_t.T * c) @ at_t
        return hessian
