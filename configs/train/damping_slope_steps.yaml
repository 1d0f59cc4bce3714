# Prosthesis damping at 2.5 degrees with one decision per walking step
# (decision: heel_strike): the damping pair is chosen at each heel strike and held to
# the next, as a microprocessor knee sets it per gait phase, and as a parameter is
# set step by step to hold a gait near an unstable cycle (amputee_gym/env/
# step_decisions.py). Every control-rate damping policy (damping_slope*, four runs)
# fell short of the best constant damping; their 50 Hz exploration noise is a
# disturbance the marginal gait must survive as well. damping_slope's bounds, so its
# best-fixed-damping baseline (3000, 3000: 602.5 steps) compares directly.
# Timesteps here are decisions (~25 control steps each).
name: damping_slope_steps
decision: heel_strike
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
total_timesteps: 80000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.98}
ppo:
  n_steps: 64
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.5}
eval: {freq_steps: 4000, episodes: 10}
checkpoint: {freq_steps: 10000}
