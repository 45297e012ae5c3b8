# Piecewise soft sensor (PSS) calibration, as in Fig. 6 of Wang et al.:
# relative resistance change dR/R0 = gain * strain + offset, strain = (l - l0) / l0.
# The gains, offsets and resistances below are placeholders until a calibration
# run (python -m rdsr_model calibrate) writes measured ones. SI units.
pss_calibration:
  channels: [S1, S2, S3, S4, S5, S6, S7, S8, S9, S10, S11, S12, S13, S14, S15, S16, S17, S18]
  circuit:
    type: voltage_divider        # or 'direct': resistance = ohms_per_volt * voltage
    supply_voltage: 5.0          # V across sensor + reference resistor
    reference_resistance: 10000.0  # ohm; the DAQ reads the voltage across the sensor
  defaults:
    rest_length: 0.050           # m, the sensor span
    rest_resistance: 10000.0     # ohm at rest length
    gain: 2.5
    offset: 0.0
  sensors: {}                    # per-sensor overrides, e.g. S10: {gain: 2.3, offset: 0.01}
