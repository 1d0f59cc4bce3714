# Fine-tuning (--init-from runs/hip_damping) with hip_level_strides' reward (forward
# weight 6, step-length shaping w_step L^2 per heel strike, half the energy weight) and
# a longer horizon (gamma 0.995, ~4 s): every hip-only policy shuffled at 0.23 m steps;
# here the prosthesis damping is an action too, so the swing knee's extension can be
# timed. An attempt at 0.8 m/s.
base: ../../configs/train/hip_damping.yaml
name: hip_damping_strides
env:
  fall_height: 0.6  # hip_damping's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 200.0, energy: 0.5, alive: 0.5}
total_timesteps: 1500000
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
checkpoint: {freq_steps: 100000}
