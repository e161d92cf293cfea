# A seated person breathing (2 mm amplitude, 4 mm peak to peak, at 0.25 Hz: 15 breaths a
# minute) with a heartbeat on top (0.3 mm at 1.15 Hz: 69 beats a minute), 24 GHz single-channel
# front end, -20 dBW noise and a static interferer (the motion paper's setting).
# `fmcw-radar process --track` gives vibration and vital_signs from it (docs/tracking.md).
name: vital_signs_24ghz
description: breathing (0.25 Hz) and heartbeat (1.15 Hz) at 1.2 m (24 GHz)
radar: bgt24_24ghz
duration_s: 30.0
seed: 12
repeat: true                # streamed forever (driver, emulator): replay the motion
noise:
  power_dbw: -20.0
targets:
  - name: chest
    range_m: 1.2
    vibration: {amplitude_m: 0.002, frequency_hz: 0.25}
    extra_vibrations:
      - {amplitude_m: 0.0003, frequency_hz: 1.15, phase_deg: 30.0}
clutter:
  - {range_m: 3.2, amplitude: 0.5}
