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
PSS calibration: DAQ voltage -> resistance -> strain -> length (the paper's Fig. 6).

The file may also hold, per sensor, the ``length_noise`` (m) the calibration fit left, and
the tip-load estimator's tare (``pss_calibration.tare``): the length offsets (m) per sensor,
measured minus predicted while the tip was unloaded, with the rod command and the stamp they
were taken at, and the body-modulus scales per module the estimator learned
(``pss_calibration.modulus``: its self-calibration, the prior of its next start). The sensor
node uses none of them.
"""

from __future__ import annotations

import math
import os
import tempfile
from itertools import takewhile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..gvs.yaml_config import ConfigError, Reader, read_yaml
from ..resources import config_path


@dataclass(frozen=True)
class Calibration:
    """Per-channel linear relation dR/R0 = gain * strain + offset, and the read-out circuit."""

    names: tuple[str, ...]  # sensor of each DAQ channel
    circuit: str  # 'voltage_divider' or 'direct'
    supply_voltage: float
    reference_resistance: float
    ohms_per_volt: float
    rest_length: np.ndarray
    rest_resistance: np.ndarray
    gain: np.ndarray
    offset: np.ndarray
    tare: dict[str, float] = field(default_factory=dict)   # sensor -> length offset (m)
    modulus: dict[str, float] = field(default_factory=dict)    # module -> modulus scale
    length_noise: np.ndarray | None = None   # m per channel, the fit's residual; NaN: none

    @property
    def voltage_range(self) -> tuple[float, float]:
        """Open range of voltages the circuit can produce."""
        return (0.0, self.supply_voltage) if self.circuit == 'voltage_divider' else (0.0, np.inf)

    def resistance(self, voltage: np.ndarray) -> np.ndarray:
        """Return the sensor resistances (ohm) for channel voltages (V)."""
        v = np.asarray(voltage, dtype=float)
        if self.circuit == 'voltage_divider':
            return self.reference_resistance * v / (self.supply_voltage - v)
        return self.ohms_per_volt * v

    def voltage(self, resistance: np.ndarray) -> np.ndarray:
        """Inverse of ``resistance``, for simulated sessions."""
        r = np.asarray(resistance, dtype=float)
        if self.circuit == 'voltage_divider':
            return self.supply_voltage * r / (self.reference_resistance + r)
        return r / self.ohms_per_volt

    def lengths(self, voltage: np.ndarray) -> np.ndarray:
        """Return each sensor's length (m) for channel voltages; ValueError names a bad channel."""
        v = np.asarray(voltage, dtype=float)
        if v.shape != (len(self.names),):
            raise ValueError(f'data: expected {len(self.names)} channels, got {v.size}')
        low, high = self.voltage_range
        bad = ~np.isfinite(v) | (v <= low) | (v >= high)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            value = f'{float(v[i])!r} V' if np.isfinite(v[i]) else 'not a finite number,'
            accepted = f'({low:g}, {high:g}) V' if np.isfinite(high) else f'above {low:g} V'
            raise ValueError(
                f'data[{i}] ({self.names[i]}): {value} outside the circuit range {accepted}'
            )
        relative = self.resistance(v) / self.rest_resistance - 1.0
        strain = (relative - self.offset) / self.gain
        return self.rest_length * (1.0 + strain)

    def voltages_for(self, lengths: np.ndarray) -> np.ndarray:
        """Channel voltages that read as the given lengths (inverse of ``lengths``)."""
        strain = np.asarray(lengths, dtype=float) / self.rest_length - 1.0
        return self.voltage(self.rest_resistance * (1.0 + self.gain * strain + self.offset))


def load_calibration(path: str | Path | None = None) -> Calibration:
    """Load and validate a calibration YAML (default: the bundled one); errors name the key."""
    data = read_yaml(path or config_path('pss_calibration.yaml'))
    top = Reader(data, '').child('pss_calibration')
    names = top.get('channels')
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ConfigError('pss_calibration.channels: expected a list of sensor names')
    if len(set(names)) != len(names):
        raise ConfigError('pss_calibration.channels: sensor names must be unique')
    circuit = top.child('circuit')
    kind = circuit.get('type')
    if kind not in ('voltage_divider', 'direct'):
        raise ConfigError(
            f'pss_calibration.circuit.type: {kind!r}; accepted values voltage_divider, direct'
        )
    base = top.child('defaults')
    overrides = top.get('sensors', {}) or {}
    if not isinstance(overrides, dict) or not set(overrides) <= set(names):
        raise ConfigError(
            f'pss_calibration.sensors: keys must be channel names, got {list(overrides)}'
        )
    rows = []
    for name in names:
        merged = dict(base.data, **(overrides.get(name) or {}))
        r = Reader(merged, f'pss_calibration.sensors.{name}')
        rows.append(
            (
                r.number('rest_length', 0.0, 10.0, low_open=True),
                r.number('rest_resistance', 0.0, 1e12, low_open=True),
                r.number('gain', -1e6, 1e6),
                r.number('offset', -1e3, 1e3),
                r.number('length_noise', 0.0, 0.01, low_open=True)
                if 'length_noise' in merged else math.nan,
            )
        )
        if rows[-1][2] == 0.0:
            raise ConfigError(f'pss_calibration.sensors.{name}.gain: must be nonzero')
    rest_length, rest_resistance, gain, offset, noise = (np.array(col) for col in zip(*rows))
    tare, modulus = _tare(top), _modulus(top)
    divider = kind == 'voltage_divider'
    return Calibration(
        names=tuple(names),
        circuit=kind,
        supply_voltage=(
            circuit.number('supply_voltage', 0.0, 1e4, low_open=True) if divider else 0.0
        ),
        reference_resistance=(
            circuit.number('reference_resistance', 0.0, 1e12, low_open=True) if divider else 0.0
        ),
        ohms_per_volt=(
            0.0 if divider else circuit.number('ohms_per_volt', 0.0, 1e12, low_open=True)
        ),
        rest_length=rest_length,
        rest_resistance=rest_resistance,
        gain=gain,
        offset=offset,
        tare=tare,
        modulus=modulus,
        length_noise=noise,
    )


TARE_LIMIT = 0.05   # m: a tare offset beyond this is not an offset


def _tare(top: Reader) -> dict[str, float]:
    """Read ``pss_calibration.tare.offsets`` (sensor -> m); empty without a tare."""
    if top.get('tare', None) is None:
        return {}
    offsets = top.child('tare').child('offsets')
    if not isinstance(offsets.data, dict):
        raise ConfigError('pss_calibration.tare.offsets: expected a mapping sensor: offset (m)')
    return {str(name): offsets.number(name, -TARE_LIMIT, TARE_LIMIT) for name in offsets.data}


MODULUS_LIMITS = (0.1, 10.0)     # a recorded modulus scale outside is not a correction


def _modulus(top: Reader) -> dict[str, float]:
    """Read ``pss_calibration.modulus.scales`` (module -> scale); empty without one."""
    if top.get('modulus', None) is None:
        return {}
    scales = top.child('modulus').child('scales')
    return {str(name): scales.number(name, *MODULUS_LIMITS) for name in scales.data}


def modulus_scales(path: str | Path, modules: tuple[str, ...]) -> np.ndarray:
    """Return the modulus scales file ``path`` records, in ``modules`` order; 1 where none."""
    return _recorded(path, 'modulus', list(modules), 1.0, 'modulus scale', 'a module',
                     ', '.join(modules))


def tare_offsets(path: str | Path, names: list[str]) -> np.ndarray:
    """Return the tare offsets (m) file ``path`` records, in ``names`` order; '' gives zeros."""
    return _recorded(path, 'tare', names, 0.0, 'tare offset', 'a sensor',
                     f'{names[0]}..{names[-1]}')


def _recorded(path: str | Path, section: str, names: list[str], default: float, what: str,
              whose: str, listed: str) -> np.ndarray:
    """Return what ``section`` of file ``path`` records by name, in ``names`` order."""
    if not path:
        return np.full(len(names), default)
    try:
        recorded = getattr(load_calibration(path), section)
    except ConfigError as err:
        raise ConfigError(f'calibration: {err}') from err
    unknown = sorted(set(recorded) - set(names))
    if unknown:
        raise ConfigError(f'calibration: {path}: {what} of {unknown[0]}, not {whose} of the '
                          f'robot ({listed})')
    return np.array([recorded.get(name, default) for name in names])


def recorded_noise(path: str | Path, names: list[str]) -> np.ndarray:
    """Return the length noise (m) file ``path`` records per sensor, NaN where none or ''."""
    if not path:
        return np.full(len(names), math.nan)
    try:
        calibration = load_calibration(path)
    except ConfigError as err:
        raise ConfigError(f'calibration: {err}') from err
    recorded = dict(zip(calibration.names, calibration.length_noise))
    return np.array([recorded.get(name, math.nan) for name in names])


def record_tare(path: str | Path, offsets: dict[str, float], rod_lengths, stamp_ns: int) -> None:
    """
    Write a tare into the calibration file ``path``, atomically; the rest is kept.

    ``offsets`` are the length offsets (m) by sensor, ``rod_lengths`` the command (m) and
    ``stamp_ns`` the stamp of the measurement they come from. The file's leading comment
    lines are kept; ConfigError if it cannot be read, OSError if it cannot be written.
    """
    _record(path, 'tare', {'stamp_ns': int(stamp_ns),
                           'rod_lengths': [float(v) for v in rod_lengths],
                           'offsets': {name: float(v) for name, v in offsets.items()}})


def record_modulus(path: str | Path, scales: dict[str, float], estimates: int,
                   stamp_ns: int) -> None:
    """
    Write the modulus scales per module into the calibration file ``path``, as ``record_tare``.

    ``estimates``: how many estimates they were learned from; ``stamp_ns``: the last one's.
    """
    _record(path, 'modulus', {'stamp_ns': int(stamp_ns), 'estimates': int(estimates),
                              'scales': {name: float(v) for name, v in scales.items()}})


def _record(path: str | Path, key: str, value: dict) -> None:
    """Set ``pss_calibration.<key>`` in a valid calibration file, atomically, header kept."""
    path = Path(path)
    load_calibration(path)                      # only a valid calibration is written into
    text = path.read_text()
    data = read_yaml(path)
    data['pss_calibration'][key] = value
    header = ''.join(f'{line}\n' for line in takewhile(lambda line: line.startswith('#'),
                                                       text.splitlines()))
    handle, scratch = tempfile.mkstemp(prefix=f'.{path.name}.', dir=path.parent)
    try:
        with os.fdopen(handle, 'w') as out:
            out.write(header + yaml.safe_dump(data, sort_keys=False))
        os.chmod(scratch, path.stat().st_mode & 0o7777)
        os.replace(scratch, path)
    except BaseException:
        Path(scratch).unlink(missing_ok=True)
        raise
