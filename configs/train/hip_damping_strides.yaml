# Fine-tuning (--init-from runs/hip_damping) with hip_level_strides' reward (forward
# weight 6, step-length shaping w_step L^2 per heel strike, half the energy weight) and
# a longer horizon (gamma 0.995, ~4 s): every hip-only policy shuffled at 0.23 m steps;
# here the prosthesis damping is an action too, so the swing knee's extension can be
# timed. An attempt at 0.8 m/s.
name: hip_damping_strides
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, step_length: 200.0, energy: 0.5, alive: 0.5}
  max_hip_torque: 60.0
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1500000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.995}
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 100000}
