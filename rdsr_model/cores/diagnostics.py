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
Each node's status on /diagnostics (diagnostic_msgs/DiagnosticArray, one status per node).

Warnings and errors go out at once; OK statuses at most once per ``period`` seconds of message
stamps, so a fast command stream does not flood the topic.
"""

from __future__ import annotations

from typing import Any, Callable

from . import messages as msgs
from .topics import DIAGNOSTICS

STATUS_NAMES = {'model_node': 'rdsr_model: statics', 'sensor_node': 'rdsr_model: sensors',
                'estimator_node': 'rdsr_model: tip load',
                'inverse_node': 'rdsr_model: inverse statics',
                'sim_node': 'rdsr_model: simulated robot',
                'controller_node': 'rdsr_model: control'}
HARDWARE_ID = 'rdsr_model'    # offline; a live node sets its fully qualified name


class StatusReporter:
    """
    Publishes one node's status; remembers the last warning or error it carried.

    ``hardware_id`` tells the statuses of two nodes of one kind apart (two robots' model nodes):
    a live node sets its fully qualified name there.
    """

    def __init__(self, factory: msgs.MessageFactory, publish: Callable[[str, Any], None],
                 node: str, period: float):
        self.factory = factory
        self.publish = publish
        self.name = STATUS_NAMES[node]
        self.hardware_id = HARDWARE_ID
        self.period = period
        self.last_error = ''
        self._last_ok: int | None = None     # stamp of the last OK status published

    def would_publish(self, stamp: int, level: int) -> bool:
        """Tell whether ``report`` would publish a status of ``level`` at ``stamp`` now."""
        return level != msgs.OK or msgs.due(stamp, self._last_ok, self.period)

    def report(self, stamp: int, level: int, message: str, values: dict) -> None:
        """Publish a status with ``values`` (and the last error), unless an OK comes too soon."""
        if level != msgs.OK:
            self.last_error = message
        elif not msgs.due(stamp, self._last_ok, self.period):
            return
        else:
            self._last_ok = stamp
        status = dict(level=level, name=self.name, message=message, hardware_id=self.hardware_id,
                      values={**values, 'last_error': self.last_error})
        self.publish(DIAGNOSTICS.name, msgs.diagnostic_array(self.factory, stamp, [status]))
