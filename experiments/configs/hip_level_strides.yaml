# Fine-tuning (--init-from runs/hip_level_faster) with step-length shaping,
# w_step L^2 per heel strike: every hip_level policy so far shuffled at 0.23 m steps
# and stalled below 0.5 m/s; at one speed this term pays for fewer, longer steps.
# An attempt at 0.8 m/s. Trained from scratch with it, PPO found a lunge-and-fall
# (two long steps, 62 control steps) and stayed there for 275k steps.
base: ../../configs/train/hip_level.yaml
name: hip_level_strides
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 200.0, energy: 0.5, alive: 0.5}
total_timesteps: 300000
