# The learned knee (configs/train/trunk_damping.yaml) trained on the battery's kinds of
# ground, not its seeds: each episode draws slopes that change (±5°, every 1-3 m),
# rough ground (0-20 mm rms) or a step down (12-18 cm, 3-8 m ahead), with equal
# probability, where the reference config trains on rough ground alone and gains
# nothing on slopes and steps down (docs/results.md §14). Pushes, randomisation and
# reward as the reference config's.
base: ../../configs/train/trunk_damping.yaml
name: trunk_damping_battery_ground
env:
  terrain:
    kind: mix
    of:
      - {kind: slopes, angle_deg: [-5, 5], segment_m: [1, 3]}
      - {kind: rough, rms_m: [0.0, 0.02], correlation_m: 0.3}
      - {kind: step_down, depth_m: [0.12, 0.18], x_m: [3, 8]}
