# Prosthesis damping only at 2.5 degrees, where the passive gait is marginal (stable
# cycle at 2.25, unstable at 2.7): damping_slope_survive's survival-weighted reward with
# the grouped, pinned vector env (8 envs, 2 workers), 4x its timesteps and a longer
# horizon (gamma 0.998, ~10 s: fixed damping falls after ~12 s on average, through an
# instability that grows over many steps).
base: ../../configs/train/damping_slope.yaml
name: damping_slope_stable
env:
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
n_envs: 8
envs_per_worker: 4
pin_workers: true
total_timesteps: 1500000
normalize: {gamma: 0.998}
ppo: {n_steps: 256, batch_size: 256, gamma: 0.998}
eval: {freq_steps: 50000, episodes: 10}
checkpoint: {freq_steps: 100000}
