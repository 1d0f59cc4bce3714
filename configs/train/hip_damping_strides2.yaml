# A second fine-tune (--init-from runs/hip_damping_strides) with 5x the step-length
# shaping (w_step = 1000 /m^2): hip_damping_strides lengthened the steps from 0.225 to
# 0.28 m and reached 0.535 m/s; at one speed the term now pays about as much per
# metre as the forward term.
name: hip_damping_strides2
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, step_length: 1000.0, energy: 0.5, alive: 0.5}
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
