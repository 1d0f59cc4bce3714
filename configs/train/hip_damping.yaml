# Hip torque and prosthesis damping together, on level ground (hip_level's reward).
# Eight envs in two pinned worker processes; the rollout is 8 x 256 = 2048 steps, as
# hip_level's 2 x 1024. hip_level's two cures (docs/results.md §12, §16): training
# episodes end when the hip falls below 0.9 leg lengths, and every training action
# carries Gaussian noise of 0.1 (6 N·m of hip torque, 150 N·s/m of damping). Evaluation
# keeps the env's fall height of 0.6 leg lengths and no noise.
name: hip_damping
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}
  max_hip_torque: 60.0
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
  fall_height: 0.9
  action_noise: 0.1
eval_env: {fall_height: 0.6, action_noise: 0.0}
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1000000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 50000}
