# hip_damping with generalized state-dependent exploration (gSDE: Raffin, Kober & Stulp
# 2022, CoRL, PMLR 164:1634; rl-zoo3 uses it for PyBullet walkers): the exploration
# noise is a function of the state, redrawn every 4 control steps, instead of white
# noise at 50 Hz. The PPO gaits are fragile to white action noise (evaluated with
# --action-noise 0.1, i.e. 6 N m, most episodes fall), so white exploration noise may
# keep PPO from the faster gaits it would have to try. A/B against hip_damping: same
# reward, steps and seed.
# Result: worse. Stopped at 405k steps; its evaluation episodes still fell at ~117
# control steps, where hip_damping walked the full 1000 from 250k on.
name: hip_damping_sde
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}
  max_hip_torque: 60.0
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1000000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.0}
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 50000}
