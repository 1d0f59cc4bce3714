# Stage 7, the last of the slope continuation (experiments/hip_slope_continuation.sh): on
# level ground, stage 6's policy with hip_damping_strides' speed reward (forward weight 6,
# step-length shaping 200 /m^2, a quarter of the energy weight, gamma 0.995).
base: stage6.yaml
name: hip_slope_continuation_7
env:
  reward_weights: {forward: 6.0, energy: 0.25, alive: 0.5, step_length: 200.0}
total_timesteps: 500000
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
