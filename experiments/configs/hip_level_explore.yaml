# hip_level from scratch with 3x the exploration noise (log_std_init -0.5, sigma 0.61 of
# the torque range, against 0.22) and a small entropy bonus: every hip_level policy so
# far (from scratch or fine-tuned, with step-length shaping or a slope curriculum)
# settled at 0.23-0.24 m steps and 0.37-0.50 m/s. An attempt at another gait mode.
# Eight envs in two pinned worker processes (GroupedSubprocVecEnv); the rollout is
# 8 x 256 = 2048 steps, as hip_level's 2 x 1024.
base: ../../configs/train/hip_level.yaml
name: hip_level_explore
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 3.0, energy: 0.5, alive: 0.5}
n_envs: 8
envs_per_worker: 4
pin_workers: true
total_timesteps: 1500000
ppo:
  n_steps: 256
  batch_size: 256
  ent_coef: 0.001
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5
eval: {freq_steps: 50000}
checkpoint: {freq_steps: 100000}
