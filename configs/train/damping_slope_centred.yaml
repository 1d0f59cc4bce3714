# damping_slope_stable with the damping range centred on the best constant damping
# (3000 N s/m in both directions, at the edge of [0, 3000]): the policy's initial mean
# action 0 is that damping, and it explores +-330 N s/m around it (log_std -1.5).
# Constant damping's steps before a fall vary erratically with the damping (the passive
# gait at 2.5 degrees is past its stable range), so feedback, step by step, is what can
# beat it.
# Result: no better. Stopped at 1.45M of 2M steps with no gain in evaluation from 150k
# on; its last checkpoint falls in 90 % of 20 episodes (315.9 steps).
name: damping_slope_centred
env:
  model: amputee_walker
  action_mode: damping
  slope_deg: 2.5
  control_dt: 0.02
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
  damping_bounds: [1500.0, 4500.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 2000000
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
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 50000, episodes: 10}
checkpoint: {freq_steps: 100000}
