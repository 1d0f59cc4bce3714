# hip_level with a 3x forward weight, fine-tuned from runs/hip_level (--init-from):
# the hip_level policy walks safely but slowly (0.44 m/s). Hip torque on level ground (the passive walker runs out of
# energy and falls within ~2.5 s). PPO settings after rl-zoo3's BipedalWalker/Walker2d.
base: ../../configs/train/hip_level.yaml
name: hip_level_fast
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 3.0, energy: 1.0, alive: 0.5}
total_timesteps: 500000
