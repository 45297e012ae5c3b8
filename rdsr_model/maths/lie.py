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
SE(3) utilities for the GVS model, batched over leading axes.

Twists and wrenches are ordered angular first, then linear: xi = (omega, nu).
The exponential and the tangent operator use closed forms above
``SERIES_THRESHOLD`` and Taylor series in theta**2 below it; the series carry
enough terms that both branches agree to machine precision at the switch.
"""

from __future__ import annotations

import numpy as np

SERIES_THRESHOLD = 1.0

# Taylor coefficients in theta**2 of the closed forms in ``_closed_form`` (c1..c4, d3, d4),
# generated with sympy (see test_lie for the continuity check at the switch).
_TANGENT_SERIES = np.array(
    [
        # c1 = (theta sin + 4 cos - 4) / (2 theta^2)
        [
            -0.5,
            0.0,
            1.388888888888889e-03,
            -4.96031746031746e-05,
            8.267195767195768e-07,
            -8.35070279514724e-09,
            5.735372798864862e-11,
            -2.867686399432431e-13,
            1.093344487801036e-15,
            -3.288254098649732e-18,
            8.007112253205516e-21,
            -1.6117375710961184e-23,
        ],
        # c2 = (theta (cos + 4) - 5 sin) / (2 theta^3)
        [
            1.6666666666666666e-01,
            0.0,
            -1.984126984126984e-04,
            5.5114638447971785e-06,
            -7.515632515632516e-08,
            6.423617534728645e-10,
            -3.823581865909908e-12,
            1.6868743526073125e-14,
            -5.75444467263703e-17,
            1.565835285071301e-19,
            -3.4813531535676156e-22,
            6.446950284384473e-25,
        ],
        # c3 = (theta sin / 2 + cos - 1) / theta^4
        [
            -4.1666666666666664e-02,
            2.777777777777778e-03,
            -7.440476190476191e-05,
            1.1022927689594355e-06,
            -1.043837849393405e-08,
            6.882447358637835e-11,
            -3.3456341326711696e-13,
            1.249536557486898e-15,
            -3.6992858609809485e-18,
            8.896791392450573e-21,
            -1.77291132820573e-23,
            2.975515515869757e-26,
        ],
        # c4 = (theta (cos + 2) - 3 sin) / (2 theta^5)
        [
            8.333333333333333e-03,
            -3.968253968253968e-04,
            8.267195767195768e-06,
            -1.0020843354176688e-07,
            8.029521918410807e-10,
            -4.58829823909189e-12,
            1.9680200780418645e-14,
            -6.576508197299464e-17,
            1.7615646957052136e-19,
            -3.868170170630684e-22,
            7.091645312822921e-25,
            -1.1020427836554655e-27,
        ],
        # d3 = c3'(theta) / theta
        [
            5.555555555555556e-03,
            -2.9761904761904765e-04,
            6.613756613756614e-06,
            -8.35070279514724e-08,
            6.882447358637835e-10,
            -4.014760959205403e-12,
            1.7493511804816575e-14,
            -5.918857377569518e-17,
            1.6014224506411032e-19,
            -3.5458226564114604e-22,
            6.546134134913465e-25,
            -1.0233254419657895e-27,
        ],
        # d4 = c4'(theta) / theta
        [
            -7.936507936507937e-04,
            3.306878306878307e-05,
            -6.012506012506013e-07,
            6.423617534728646e-09,
            -4.58829823909189e-11,
            2.3616240936502375e-13,
            -9.207111476219249e-16,
            2.8185035131283417e-18,
            -6.962706307135231e-21,
            1.418329062564584e-23,
            -2.424494124042024e-26,
            3.5287084205716874e-29,
        ],
    ]
)


def _exp_series_coefficients(terms: int = 12) -> np.ndarray:
    """Series in theta**2 of sin/theta, (1-cos)/theta^2, (theta-sin)/theta^3."""
    k = np.arange(terms)
    sign = (-1.0) ** k
    fact = np.array([float(np.prod(np.arange(1, m + 1))) for m in range(2 * terms + 4)])
    return np.stack([sign / fact[2 * k + 1], sign / fact[2 * k + 2], sign / fact[2 * k + 3]])


_EXP_SERIES = _exp_series_coefficients()


def _horner(coefficients: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Evaluate rows of power series in t2 = theta**2; returns (rows, ...)."""
    t2 = np.asarray(t2)
    shape = (-1,) + (1,) * t2.ndim
    out = np.broadcast_to(coefficients[:, -1].reshape(shape), (coefficients.shape[0],) + t2.shape)
    for column in coefficients.T[-2::-1]:
        out = out * t2 + column.reshape(shape)
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix of 3-vectors, (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def hat(xi: np.ndarray) -> np.ndarray:
    """se(3) matrix of twists, (..., 6) -> (..., 4, 4)."""
    xi = np.asarray(xi, dtype=float)
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = skew(xi[..., :3])
    out[..., :3, 3] = xi[..., 3:]
    return out


def ad(xi: np.ndarray) -> np.ndarray:
    """Adjoint operator of se(3): ad_xi = [[w~, 0], [v~, w~]]."""
    xi = np.asarray(xi, dtype=float)
    w = skew(xi[..., :3])
    out = np.zeros(xi.shape[:-1] + (6, 6))
    out[..., :3, :3] = w
    out[..., 3:, 3:] = w
    out[..., 3:, :3] = skew(xi[..., 3:])
    return out


def ad_transpose_wrench(wrench: np.ndarray) -> np.ndarray:
    """Matrix M(F) with ad_v^T F = M(F) v for every twist v."""
    wrench = np.asarray(wrench, dtype=float)
    m = skew(wrench[..., :3])
    f = skew(wrench[..., 3:])
    out = np.zeros(wrench.shape[:-1] + (6, 6))
    out[..., :3, :3] = m
    out[..., :3, 3:] = f
    out[..., 3:, :3] = f
    return out


def adjoint(g: np.ndarray) -> np.ndarray:
    """Ad_g = [[R, 0], [p~ R, R]] of SE(3) matrices (..., 4, 4)."""
    r = g[..., :3, :3]
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = r
    out[..., 3:, 3:] = r
    out[..., 3:, :3] = skew(g[..., :3, 3]) @ r
    return out


def adjoint_inverse(g: np.ndarray) -> np.ndarray:
    """Ad_{g^-1} = [[R^T, 0], [-R^T p~, R^T]] without inverting g."""
    rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = rt
    out[..., 3:, 3:] = rt
    out[..., 3:, :3] = -rt @ skew(g[..., :3, 3])
    return out


def inverse(g: np.ndarray) -> np.ndarray:
    """Inverse of SE(3) matrices."""
    rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros_like(g)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum('...ij,...j->...i', rt, g[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _theta(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t2 = np.einsum('...i,...i->...', xi[..., :3], xi[..., :3])
    return np.sqrt(t2), t2


def _branches(theta: np.ndarray, series: np.ndarray, closed) -> np.ndarray:
    """Series below SERIES_THRESHOLD, closed form above; (rows, ...) per theta."""
    small = theta < SERIES_THRESHOLD
    out = np.empty((series.shape[0],) + theta.shape)
    if small.all():
        return _horner(series, theta**2)
    if small.any():
        out[:, small] = _horner(series, theta[small] ** 2)
    out[:, ~small] = closed(theta[~small])
    return out


def _exp_closed_form(t: np.ndarray) -> np.ndarray:
    s = np.sin(t)
    return np.stack([s / t, (1.0 - np.cos(t)) / t**2, (t - s) / t**3])


def exp_se3(xi: np.ndarray) -> np.ndarray:
    """SE(3) exponential of twists (..., 6) -> (..., 4, 4), eq. (3)."""
    xi = np.asarray(xi, dtype=float)
    theta, _ = _theta(xi)
    a, b, c = _branches(theta, _EXP_SERIES, _exp_closed_form)
    w = skew(xi[..., :3])
    w2 = w @ w
    eye = np.eye(3)
    rot = eye + a[..., None, None] * w + b[..., None, None] * w2
    v = eye + b[..., None, None] * w + c[..., None, None] * w2
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = (v @ xi[..., 3:, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def _closed_form(theta: np.ndarray) -> np.ndarray:
    s, c = np.sin(theta), np.cos(theta)
    t = theta
    return np.stack(
        [
            (t * s + 4.0 * c - 4.0) / (2.0 * t**2),
            (t * (c + 4.0) - 5.0 * s) / (2.0 * t**3),
            (t * s / 2.0 + c - 1.0) / t**4,
            (t * (c + 2.0) - 3.0 * s) / (2.0 * t**5),
            (t**2 * c - 5.0 * t * s - 8.0 * c + 8.0) / (2.0 * t**6),
            (-(t**2) * s - 7.0 * t * c - 8.0 * t + 15.0 * s) / (2.0 * t**7),
        ]
    )


def tangent_coefficients(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Coefficients c_m and d_m = c_m'(theta)/theta, m = 0..4, of T(Omega).

    T(Omega) = sum_m c_m ad_Omega^m is the Cayley-Hamilton form of
    sum_k (-ad_Omega)^k / (k+1)!, valid because ad_Omega satisfies
    x (x^2 + theta^2)^2 = 0. The derivatives pair up: d1 = theta^2 d3 and
    d2 = theta^2 d4. Returns arrays of shape (5, ...).
    """
    theta = np.asarray(theta, dtype=float)
    values = _branches(theta, _TANGENT_SERIES, _closed_form)
    t2 = theta**2
    c = np.concatenate([np.ones((1,) + theta.shape), values[:4]])
    d = np.stack([np.zeros(theta.shape), t2 * values[4], t2 * values[5], values[4], values[5]])
    return c, d


class TangentMap:
    """
    Tangent operator T(Omega) = dexp_{-Omega} of a batch of twists (N, 6).

    exp(Omega)^-1 d exp(Omega) = (T dOmega)^; the class also gives the first derivative.
    """

    def __init__(self, xi: np.ndarray):
        self.xi = np.asarray(xi, dtype=float)
        self.c, self.d = tangent_coefficients(_theta(self.xi)[0])
        self.ad = ad(self.xi)
        self._powers: list[np.ndarray] | None = None

    def matrix(self) -> np.ndarray:
        """Return the tangent operator as 6x6 matrices (batched like ``xi``)."""
        out = np.broadcast_to(np.eye(6), self.ad.shape).copy()
        power = out.copy()
        for m in range(1, 5):
            power = power @ self.ad
            out += self.c[m][:, None, None] * power
        return out

    def apply(self, columns: np.ndarray) -> np.ndarray:
        """T @ columns for columns (N, 6, n); keeps ad^r @ columns for ``gradient``."""
        powers = [columns]
        for _ in range(4):
            powers.append(self.ad @ powers[-1])
        self._powers = powers
        return sum(self.c[m][:, None, None] * powers[m] for m in range(5))

    def _duals(self, wrench: np.ndarray) -> list[np.ndarray]:
        at = np.swapaxes(self.ad, -1, -2)
        duals = [wrench[..., None]]
        for _ in range(4):
            duals.append(at @ duals[-1])
        return duals

    def transpose_apply(self, wrench: np.ndarray) -> np.ndarray:
        """T^T @ wrench for wrenches (N, 6)."""
        duals = self._duals(wrench)
        return sum(self.c[m][:, None] * duals[m][..., 0] for m in range(5))

    def gradient(self, wrench: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """
        Return d(W^T T(Omega) a_j)/dOmega, shape (N, 6, n).

        W are wrenches (N, 6), a_j the columns (N, 6, n) last given to ``apply``.
        """
        powers = self._powers
        if powers is None or powers[0] is not columns:
            self.apply(columns)
            powers = self._powers
        duals = self._duals(wrench)
        # Through theta: sum_m d_m (W^T ad^m a_j) [omega; 0].
        scalar = sum(
            self.d[m][:, None] * (np.swapaxes(duals[m], 1, 2) @ columns)[:, 0, :]
            for m in range(1, 5)
        )
        grad = np.zeros(columns.shape)
        grad[:, :3, :] = self.xi[:, :3, None] * scalar[:, None, :]
        # Through the powers of ad: -sum_l M(Y_l) sum_r c_{r+l+1} ad^r a_j.
        for ell in range(4):
            z = sum(self.c[r + ell + 1][:, None, None] * powers[r] for r in range(4 - ell))
            grad -= ad_transpose_wrench(duals[ell][..., 0]) @ z
        return grad


def tangent_operator(xi: np.ndarray) -> np.ndarray:
    """T(Omega) as 6x6 matrices, for twists (..., 6)."""
    xi = np.asarray(xi, dtype=float)
    return TangentMap(xi.reshape(-1, 6)).matrix().reshape(xi.shape[:-1] + (6, 6))
