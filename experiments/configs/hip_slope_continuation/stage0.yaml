# Stage 0 of a slope continuation for hip_level (experiments/hip_slope_continuation.sh runs
# stages 0-7, each fine-tuned from the one before with --init-from). Hip torque only,
# from scratch on 2.0-2.5 degrees, where gravity still pays part of the heel-strike
# losses and the gait takes long steps; later stages take the slope away in steps of
# 0.5 degree, so that PPO could keep that long-step gait and replace gravity's work
# with the hip's. Small exploration noise (log_std -2.5: 5 N m) so as not to knock
# over the marginal slope gait.
name: hip_slope_continuation_0
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: [2.0, 2.5]
  control_dt: 0.02
  reward_weights: {forward: 3.0, energy: 0.5, alive: 0.5}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 300000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -2.5
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 50000}
eval_env: {slope_deg: 2.0}
