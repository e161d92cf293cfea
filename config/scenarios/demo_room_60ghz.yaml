# The default scene (driver_node, radar_sim.launch.py, `make demo`): a room seen by the 60 GHz
# TDM-MIMO preset. Two people walk (imaging shows them as moving points with their radial
# velocity) and one sits still and breathes (5 mm at 0.3 Hz: tracking_node finds that range bin
# on its own within its 3 s acquisition and follows the chest sub-millimetre); a wall, a table
# and antenna coupling are the static clutter. The walkers never come near the seated person's
# range bin (a mover crossing a tracked bin disturbs any single-bin tracker). Streamed forever,
# the 10 s motion replays: the walkers start again, the breathing (3 whole cycles) goes on
# without a step.
name: demo_room_60ghz
description: Two people walking, one seated and breathing; wall, table, antenna coupling
radar: iwr6843_60ghz
duration_s: 10.0            # 200 frames of 50 ms
seed: 7
repeat: true                # streamed forever (driver, emulator): replay the motion
path_loss_reference_m: 1.0  # amplitudes at 1 m; amplitude ~ R^-2 (power ~ R^-4)
noise:
  snr_db: 40.0              # of an amplitude-1 target at 1 m
targets:
  - name: walker_left
    range_m: 6.0
    azimuth_deg: 20.0
    elevation_deg: 0.0
    velocity_mps: -0.3      # approaching: 6.0 -> 3.0 m
    amplitude: 4.0
  - name: walker_right
    range_m: 2.6
    azimuth_deg: -15.0
    elevation_deg: 5.0
    velocity_mps: 0.3       # receding: 2.6 -> 5.6 m
    amplitude: 3.0
  - name: seated_breathing
    range_m: 1.5
    azimuth_deg: -2.0
    elevation_deg: -5.0
    amplitude: 2.0
    vibration: {amplitude_m: 0.005, frequency_hz: 0.3}   # breathing chest
clutter:
  - {range_m: 7.5, azimuth_deg: 0.0, elevation_deg: 0.0, amplitude: 10.0}    # back wall
  - {range_m: 3.2, azimuth_deg: 35.0, elevation_deg: -10.0, amplitude: 2.0}  # table edge
coupling:
  leakage_amplitude: 0.5
  leakage_range_m: 0.04
  dc_offset: [0.05, -0.02]
