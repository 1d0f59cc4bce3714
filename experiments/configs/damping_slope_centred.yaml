# damping_slope_stable with the damping range centred on the best constant damping
# (3000 N s/m in both directions, at the edge of [0, 3000]): the policy's initial mean
# action 0 is that damping, and it explores +-330 N s/m around it (log_std -1.5).
# Constant damping's steps before a fall vary erratically with the damping (the passive
# gait at 2.5 degrees is past its stable range), so feedback, step by step, is what can
# beat it.
base: ../../configs/train/damping_slope.yaml
name: damping_slope_centred
env:
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
  damping_bounds: [1500.0, 4500.0]
n_envs: 8
envs_per_worker: 4
pin_workers: true
total_timesteps: 2000000
normalize: {gamma: 0.998}
ppo:
  n_steps: 256
  batch_size: 256
  gamma: 0.998
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.5
eval: {freq_steps: 50000, episodes: 10}
checkpoint: {freq_steps: 100000}
