checkpoint:
  freq_steps: 50000
controller: null
decision: control
env:
  action_mode: hip
  action_noise: 0.1
  control_dt: 0.02
  fall_height: 0.9
  max_hip_torque: 60.0
  model: amputee_walker
  reset_noise_scale: 0.002
  reward_weights:
    alive: 0.5
    energy: 1.0
    forward: 1.0
  slope_deg: 0.0
envs_per_worker: 1
eval:
  episodes: 5
  freq_steps: 25000
eval_env:
  action_noise: 0.0
  fall_height: 0.6
max_episode_steps: 1000
n_envs: 2
name: p0_seed2
normalize:
  clip_obs: 10.0
  gamma: 0.99
  norm_obs: true
  norm_reward: true
pin_workers: false
ppo:
  batch_size: 128
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: 0.0003
  max_grad_norm: 0.5
  n_epochs: 10
  n_steps: 1024
  policy_kwargs:
    log_std_init: -1.5
    net_arch:
    - 64
    - 64
  vf_coef: 0.5
seed: 2
total_timesteps: 1000000
