# damping_slope_steps trained on slopes drawn per episode from 2.25-2.75 degrees (the
# 2.5-degree policy walks at 2.25 and 2.5 but falls at 2.75, as constant damping does),
# evaluated at 2.5 degrees as damping_slope. One decision per walking step.
name: damping_slopes_steps
decision: heel_strike
env:
  model: amputee_walker
  action_mode: damping
  slope_deg: [2.25, 2.75]
  control_dt: 0.02
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
eval_env:
  slope_deg: 2.5
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 100000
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
