# Prosthesis damping only at 2.5 degrees, where the passive gait is marginal (stable
# cycle at 2.25, unstable at 2.7): damping_slope_survive's survival-weighted reward with
# the grouped, pinned vector env (8 envs, 2 workers), 4x its timesteps and a longer
# horizon (gamma 0.998, ~10 s: fixed damping falls after ~12 s on average, through an
# instability that grows over many steps).
# Result: 80 % falls, 406.6 steps in 20 episodes (best constant 602.5): no better.
name: damping_slope_stable
env:
  model: amputee_walker
  action_mode: damping
  slope_deg: 2.5
  control_dt: 0.02
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1500000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.998}
ppo:
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.998
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
eval: {freq_steps: 50000, episodes: 10}
checkpoint: {freq_steps: 100000}
