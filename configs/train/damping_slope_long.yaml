# damping_slope, longer and with less noisy updates: 2048-step rollouts per env,
# batches of 256, gamma 0.995 (a fall 5 s ahead still counts), 800k timesteps.
# The 300k run of damping_slope.yaml (gamma 0.99) did not beat the best fixed damping.
name: damping_slope_long
env:
  model: amputee_walker
  action_mode: damping
  slope_deg: 2.5
  control_dt: 0.02
  reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 2
seed: 0
total_timesteps: 800000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.995}
ppo:
  n_steps: 2048
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
eval: {freq_steps: 25000, episodes: 5}
checkpoint: {freq_steps: 50000}
