# Stage 7, the last of the slope continuation (scripts/hip_slope_continuation.sh): on
# level ground, stage 6's policy with hip_damping_strides' speed reward (forward weight 6,
# step-length shaping 200 /m^2, a quarter of the energy weight, gamma 0.995).
# Result (evaluation at 0 (20 seeds): 0.502 m/s, CoT 0.081, no falls).
# Speed fell with the slope, by 0.04-0.15 m/s per 0.5 degree, and on level ground it
# is no faster than the policies trained there (0.44-0.535 m/s).
name: hip_slope_continuation_7
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, energy: 0.25, alive: 0.5, step_length: 200.0}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 500000
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  gamma: 0.995
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -2.5
eval:
  freq_steps: 50000
  episodes: 5
checkpoint:
  freq_steps: 50000
eval_env:
  slope_deg: 0.0
