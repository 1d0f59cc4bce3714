# hip_level with a 6x forward weight and half the energy weight, fine-tuned from
# runs/hip_level_fast (--init-from); an attempt at the 0.8 m/s target, since the
# hip_level policy walks safely but slowly (0.44 m/s). Hip torque on level ground.
name: hip_level_faster
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, energy: 0.5, alive: 0.5}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 2
seed: 0
total_timesteps: 300000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 25000, episodes: 5}
checkpoint: {freq_steps: 50000}
