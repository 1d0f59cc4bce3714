# hip_level from scratch with 3x the exploration noise (log_std_init -0.5, sigma 0.61 of
# the torque range, against 0.22) and a small entropy bonus: every hip_level policy so
# far (from scratch or fine-tuned, with step-length shaping or a slope curriculum)
# settled at 0.23-0.24 m steps and 0.37-0.50 m/s. An attempt at another gait mode.
# Eight envs in two pinned worker processes (GroupedSubprocVecEnv); the rollout is
# 8 x 256 = 2048 steps, as hip_level's 2 x 1024.
name: hip_level_explore
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 3.0, energy: 0.5, alive: 0.5}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1500000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.5}
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 100000}
