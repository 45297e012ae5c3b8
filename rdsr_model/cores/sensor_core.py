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
Transport-free core of the sensor node.

DAQ voltages -> measured PSS lengths through the calibration; measured lengths
are paired with the model's predictions by nearest stamp, and the errors and a
running RMSE per sensor (the paper's eq. 19) are published. A channel whose
length is implausible is flagged, left out of the outputs and of the errors,
and counted. Bad input never raises: it is reported on ``diagnostics`` and the
core carries on.
"""

from __future__ import annotations

import bisect
import time
from collections import deque
from typing import Any

import numpy as np

from ..gvs.yaml_config import ConfigError
from . import messages as msgs
from .node_core import NodeCore, check_range
from .parameters import SENSOR_PARAMETERS
from .pss_calibration import load_calibration


class RunningError:
    """
    Running RMSE per sensor of the length error, absolute and relative: eq. (19).

    NaN errors (implausible channels) are left out of their sensor's statistics.
    """

    def __init__(self, size: int):
        self.count = 0  # pairs
        self.counts = np.zeros(size, dtype=int)  # pairs per sensor
        self.squares = np.zeros(size)
        self.relative_squares = np.zeros(size)

    def add(self, error: np.ndarray, measured: np.ndarray) -> None:
        """Add one pair: the error and the measured length (m) per sensor."""
        ok = np.isfinite(error)
        self.count += 1
        self.counts += ok
        self.squares[ok] += error[ok] ** 2
        self.relative_squares[ok] += (error[ok] / measured[ok]) ** 2

    @property
    def rmse(self) -> np.ndarray:
        """Return the RMSE per sensor (m)."""
        return np.sqrt(self.squares / np.maximum(self.counts, 1))

    @property
    def relative_rmse(self) -> np.ndarray:
        """Return the RMSE relative to the measured length per sensor (eq. 19)."""
        return np.sqrt(self.relative_squares / np.maximum(self.counts, 1))


def _calibration(path: str):
    """Load the calibration the parameter names; ConfigError names the parameter."""
    try:
        return load_calibration(path)
    except ConfigError as err:
        raise ConfigError(f'calibration: {err}') from err


class SensorCore(NodeCore):
    """Converts DAQ voltages and compares them with the predicted sensor lengths."""

    SPECS, NODE = SENSOR_PARAMETERS, 'sensor_node'

    def __init__(self, factory, publish, parameters=None):
        super().__init__(factory, publish, parameters)
        self.calibration = _calibration(self.params['calibration'])
        self.names = list(self.calibration.names)
        self.measured: deque[tuple[int, np.ndarray]] = deque()  # NaN: implausible channel
        self.pending: deque[tuple[int, np.ndarray]] = deque()
        self.errors = RunningError(len(self.names))
        self.implausible = np.zeros(len(self.names), dtype=int)  # samples per sensor
        self.unpaired = 0
        self.restarts = 0

    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Load a new calibration; other sensors start the pairing and the errors afresh."""
        if 'calibration' not in checked:
            return {}
        calibration = _calibration(params['calibration'])
        built = {'calibration': calibration, 'names': list(calibration.names)}
        if calibration.names != self.calibration.names:
            size = len(calibration.names)
            built.update(errors=RunningError(size), implausible=np.zeros(size, dtype=int),
                         measured=deque(), pending=deque())
        return built

    @property
    def tolerance_ns(self) -> int:
        """Return the pairing tolerance (ns)."""
        return int(self.params['pairing_tolerance'] * 1e9)

    @property
    def gap_ns(self) -> int:
        """Return the largest stamp distance before a stamp counts as far (ns)."""
        return int(self.params['max_stamp_gap'] * 1e9)

    def on_voltages(self, msg, stamp: int) -> bool:
        """Convert a DAQ sample received at ``stamp`` (ns; Float64MultiArray has no header)."""
        try:
            stamp = msgs.check_stamp(stamp)
        except ValueError as err:
            self.report(time.time_ns(), msgs.ERROR, f'daq/voltages rejected: {err}')
            return False
        try:
            lengths = self.calibration.lengths(msgs.read_floats(msg))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(stamp, msgs.ERROR, f'daq/voltages rejected: {err}')
            return False
        lengths = self._flag_implausible(stamp, lengths)
        plausible = np.isfinite(lengths)
        if not plausible.any():
            return True
        self.publish(
            'pss_lengths/measured',
            msgs.joint_state(self.factory, stamp, self._names(plausible),
                             position=lengths[plausible]),
        )
        if self.measured:
            jump = stamp - self.measured[-1][0]
            if abs(jump) > self.gap_ns:
                self._restart(stamp, jump)
            elif jump < 0:
                self.report(stamp, msgs.WARN, 'daq/voltages out of stamp order: not paired')
                return True
        self.measured.append((stamp, lengths))
        self._pair(final=False)
        return True

    def on_predicted(self, msg) -> bool:
        """Queue a predicted sensor set for pairing; reject (with a diagnostic) a bad one."""
        try:
            stamp = msgs.stamp_ns(msg)
            names, lengths = msgs.read_joint_positions(msg)
            by_name = dict(zip(names, lengths))
            missing = [n for n in self.names if n not in by_name]
            if missing:
                raise ValueError(f'name: missing {missing}')
            uncalibrated = [n for n in by_name if n not in self.calibration.names]
            if uncalibrated:
                raise ValueError(
                    f'name: the robot predicts {len(by_name)} sensors, the calibration has '
                    f'{len(self.names)} channels: {", ".join(uncalibrated)} not calibrated '
                    '(calibration: a PSS calibration of this robot, one channel per sensor)')
            predicted = np.array([by_name[n] for n in self.names])
            if not np.all(np.isfinite(predicted)):
                raise ValueError('position: values must be finite numbers')
            low, high = self._plausible_range()
            check_range('position', self.names, predicted, low, high, 'm',
                        'min_length_ratio, max_length_ratio of its rest length')
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.WARN,
                        f'pss_lengths/predicted rejected: {err}')
            return False
        if self.measured and stamp - self.measured[-1][0] > self.gap_ns:
            self._far_ahead(stamp)
            return True
        if len(self.pending) >= self.params['max_pending']:
            dropped, _ = self.pending.popleft()
            self.unpaired += 1
            self.report(dropped, msgs.WARN,
                        f"more than max_pending ({self.params['max_pending']}) predictions "
                        'wait for a measurement: the oldest goes unpaired')
        self.pending.append((stamp, predicted))
        self._pair(final=False)
        return True

    def flush(self) -> None:
        """Pair what is still pending with what has been measured (end of a replay)."""
        self._pair(final=True)

    def _names(self, mask: np.ndarray) -> list[str]:
        return [n for n, keep in zip(self.names, mask) if keep]

    def _plausible_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Return each sensor's plausible lengths (m): the length ratios of its rest length."""
        rest = self.calibration.rest_length
        return self.params['min_length_ratio'] * rest, self.params['max_length_ratio'] * rest

    def _flag_implausible(self, stamp: int, lengths: np.ndarray) -> np.ndarray:
        """Return the lengths with NaN for channels outside the plausible range, warned about."""
        low, high = self._plausible_range()
        bad = ~((lengths >= low) & (lengths <= high))
        if not bad.any():
            return lengths
        self.implausible += bad
        i = int(np.flatnonzero(bad)[0])
        value = f'{lengths[i]:.6g} m' if np.isfinite(lengths[i]) else 'not a finite length'
        more = f' (and {bad.sum() - 1} more channels)' if bad.sum() > 1 else ''
        self.report(
            stamp,
            msgs.WARN,
            f'daq/voltages: {self.names[i]} reads {value}, outside the plausible range '
            f'[{low[i]:.6g}, {high[i]:.6g}] m (min_length_ratio, max_length_ratio){more}: '
            'flagged and left out of the errors',
        )
        return np.where(bad, np.nan, lengths)

    def _far_ahead(self, stamp: int) -> None:
        """Count and report a prediction too far ahead of the newest measurement to wait for."""
        self.unpaired += 1
        self.report(
            stamp,
            msgs.WARN,
            f'prediction stamped {(stamp - self.measured[-1][0]) / 1e9:.6g} s after the newest '
            f"measurement, more than max_stamp_gap ({self.params['max_stamp_gap']:g} s): "
            'not paired',
        )

    def _restart(self, stamp: int, jump: int) -> None:
        """Pair what can be paired, then start pairing afresh from the sample at ``stamp``."""
        self._pair(final=True)
        self.measured.clear()
        self.restarts += 1
        self.report(
            stamp,
            msgs.WARN,
            f'daq/voltages stamp jumped {jump / 1e9:+.6g} s, more than max_stamp_gap '
            f"({self.params['max_stamp_gap']:g} s): pairing restarted",
        )

    def _pair(self, final: bool) -> None:
        """
        Pair each prediction, in order, with the nearer of its two measured neighbours.

        A prediction waits until a measurement at or after its stamp exists, so that no
        nearer one can still come; one more than max_stamp_gap ahead of the newest
        measurement does not wait.
        """
        stamps = [s for s, _ in self.measured]
        while self.pending:
            stamp, predicted = self.pending[0]
            after = bisect.bisect_left(stamps, stamp)
            if after == len(stamps) and not final:
                if not stamps or stamp - stamps[-1] <= self.gap_ns:
                    break
                self.pending.popleft()
                self._far_ahead(stamp)
                continue
            self.pending.popleft()
            candidates = [i for i in (after - 1, after) if 0 <= i < len(stamps)]
            best = min(candidates, key=lambda i: abs(stamps[i] - stamp), default=None)
            if best is None or abs(stamps[best] - stamp) > self.tolerance_ns:
                self.unpaired += 1
                self.report(
                    stamp,
                    msgs.WARN,
                    'prediction without a measurement within the pairing tolerance',
                )
                continue
            measured = self.measured[best][1]
            error = measured - predicted
            self.errors.add(error, measured)
            paired = np.isfinite(error)
            if paired.any():
                self.publish(
                    'pss_lengths/error',
                    msgs.joint_state(self.factory, stamp, self._names(paired),
                                     position=error[paired]),
                )
            self.report(stamp, msgs.OK, 'paired')
        horizon = (
            self.pending[0][0] if self.pending else (stamps[-1] if stamps else 0)
        ) - self.tolerance_ns
        while len(self.measured) > 1 and self.measured[1][0] <= horizon:
            self.measured.popleft()

    def report(self, stamp: int, level: int, message: str) -> None:
        """Publish the sensor status (also used by the transports for unexpected errors)."""
        values = {
            'pairs': self.errors.count,
            'unpaired': self.unpaired,
            'pending': len(self.pending),
            'pairing_restarts': self.restarts,
            'implausible': int(self.implausible.sum()),
        }
        errors = self.errors
        for i, name in enumerate(self.names):
            if self.implausible[i]:
                values[f'{name} implausible'] = int(self.implausible[i])
            if errors.counts[i]:
                values[f'{name} rmse_mm'] = f'{1e3 * errors.rmse[i]:.3f}'
                values[f'{name} rmse_percent'] = f'{1e2 * errors.relative_rmse[i]:.3f}'
        self.status.report(stamp, level, message, values)
