# damping_slope_long with a survival-weighted reward (alive 1.0, forward 0.2, no
# energy term): the target is steps before a fall, which the other damping runs
# traded against speed and hydraulic work. 400k timesteps.
name: damping_slope_survive
env:
  model: amputee_walker
  action_mode: damping
  slope_deg: 2.5
  control_dt: 0.02
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 2
seed: 0
total_timesteps: 400000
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
