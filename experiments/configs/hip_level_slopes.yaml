# Hip torque, trained on slopes drawn per episode from 0-2.5 degrees and evaluated
# on level ground (eval_env): a curriculum through the slope. On the slopes the
# passive dynamics already take 0.47-0.49 m steps, which PPO on level ground alone
# never found (every hip_level policy shuffled at 0.23 m steps below 0.5 m/s).
# An attempt at the 0.8 m/s target; PPO settings as hip_level.
base: ../../configs/train/hip_level.yaml
name: hip_level_slopes
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  slope_deg: [0.0, 2.5]
  reward_weights: {forward: 3.0, energy: 1.0, alive: 0.5}
eval_env: {slope_deg: 0.0}
total_timesteps: 1200000
