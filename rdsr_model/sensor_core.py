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
running RMSE per sensor (the paper's eq. 19) are published. Bad input never
raises: it is reported on ``diagnostics`` and the core carries on.
"""

from __future__ import annotations

import bisect
from collections import deque
from typing import Any, Callable

import numpy as np

from . import messages as msgs
from .calibration import load_calibration
from .description import DescriptionError
from .parameters import SENSOR_PARAMETERS, validate, with_defaults

TOPICS = ('pss_lengths/measured', 'pss_lengths/error', 'diagnostics')
STATUS_NAME = 'rdsr_model: sensors'


class RunningError:
    """Running RMSE per sensor of the length error, absolute and relative: eq. (19)."""

    def __init__(self, size: int):
        self.count = 0
        self.squares = np.zeros(size)
        self.relative_squares = np.zeros(size)

    def add(self, error: np.ndarray, measured: np.ndarray) -> None:
        self.count += 1
        self.squares += error**2
        self.relative_squares += (error / measured) ** 2

    @property
    def rmse(self) -> np.ndarray:
        return np.sqrt(self.squares / max(self.count, 1))

    @property
    def relative_rmse(self) -> np.ndarray:
        return np.sqrt(self.relative_squares / max(self.count, 1))


class SensorCore:
    """Converts DAQ voltages and compares them with the predicted sensor lengths."""

    def __init__(
        self,
        factory: msgs.MessageFactory,
        publish: Callable[[str, Any], None],
        parameters: dict | None = None,
    ):
        self.factory = factory
        self.publish = publish
        self.params = with_defaults(SENSOR_PARAMETERS, parameters)
        self.calibration = load_calibration(self.params['calibration'])
        self.names = list(self.calibration.names)
        self.measured: deque[tuple[int, np.ndarray]] = deque()
        self.pending: deque[tuple[int, np.ndarray]] = deque()
        self.errors = RunningError(len(self.names))
        self.unpaired = 0
        self.last_error = ''
        self._last_status: int | None = None

    def set_parameters(self, changes: dict) -> tuple[bool, str]:
        try:
            checked = validate(SENSOR_PARAMETERS, changes)
            calibration = self.calibration
            if 'calibration' in checked:
                calibration = load_calibration(checked['calibration'])
        except (ValueError, DescriptionError) as err:
            return False, str(err)
        if calibration.names != self.calibration.names:
            self.errors = RunningError(len(calibration.names))
        self.calibration, self.names = calibration, list(calibration.names)
        self.params.update(checked)
        return True, ''

    @property
    def tolerance_ns(self) -> int:
        return int(self.params['pairing_tolerance'] * 1e9)

    def on_voltages(self, msg, stamp: int) -> bool:
        """Convert a DAQ sample received at ``stamp`` (ns; Float64MultiArray has no header)."""
        try:
            lengths = self.calibration.lengths(msgs.read_floats(msg))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(stamp, msgs.ERROR, f'daq/voltages rejected: {err}')
            return False
        self.publish(
            'pss_lengths/measured',
            msgs.joint_state(self.factory, stamp, self.names, position=lengths),
        )
        if self.measured and stamp < self.measured[-1][0]:
            self.report(stamp, msgs.WARN, 'daq/voltages out of stamp order: not paired')
            return True
        self.measured.append((stamp, lengths))
        self._pair(final=False)
        return True

    def on_predicted(self, msg) -> bool:
        try:
            stamp = msgs.stamp_ns(msg)
            names, lengths = msgs.read_joint_positions(msg)
            by_name = dict(zip(names, lengths))
            missing = [n for n in self.names if n not in by_name]
            if missing:
                raise ValueError(f'name: missing {missing}')
            predicted = np.array([by_name[n] for n in self.names])
            if not np.all(np.isfinite(predicted)):
                raise ValueError('position: values must be finite')
        except (ValueError, AttributeError, TypeError) as err:
            self.report(0, msgs.WARN, f'pss_lengths/predicted rejected: {err}')
            return False
        self.pending.append((stamp, predicted))
        self._pair(final=False)
        return True

    def flush(self) -> None:
        """Pair what is still pending with what has been measured (end of a replay)."""
        self._pair(final=True)

    def _pair(self, final: bool) -> None:
        """
        Pair each prediction, in order, with the nearer of its two measured neighbours.

        A prediction waits until a measurement at or after its stamp exists, so that no
        nearer one can still come.
        """
        stamps = [s for s, _ in self.measured]
        while self.pending:
            stamp, predicted = self.pending[0]
            after = bisect.bisect_left(stamps, stamp)
            if after == len(stamps) and not final:
                break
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
            self.publish(
                'pss_lengths/error',
                msgs.joint_state(self.factory, stamp, self.names, position=error),
            )
            self.report(stamp, msgs.OK, 'paired')
        horizon = (
            self.pending[0][0] if self.pending else (stamps[-1] if stamps else 0)
        ) - self.tolerance_ns
        while len(self.measured) > 1 and self.measured[1][0] <= horizon:
            self.measured.popleft()

    def report(self, stamp: int, level: int, message: str) -> None:
        """
        Publish the sensor status (also used by the transports for unexpected errors).

        Warnings and errors go at once; OK statuses at most once per diagnostics_period.
        """
        if level != msgs.OK:
            self.last_error = message
        elif not msgs.due(stamp, self._last_status, self.params['diagnostics_period']):
            return
        else:
            self._last_status = stamp
        values = {
            'pairs': self.errors.count,
            'unpaired': self.unpaired,
            'last_error': self.last_error,
        }
        if self.errors.count:
            for name, rmse, rel in zip(self.names, self.errors.rmse, self.errors.relative_rmse):
                values[f'{name} rmse_mm'] = f'{1e3 * rmse:.3f}'
                values[f'{name} rmse_percent'] = f'{1e2 * rel:.3f}'
        status = dict(
            level=level, name=STATUS_NAME, message=message, hardware_id='rdsr_model', values=values
        )
        self.publish('diagnostics', msgs.diagnostic_array(self.factory, stamp, [status]))
