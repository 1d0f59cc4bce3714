# damping_slope_long with a survival-weighted reward (alive 1.0, forward 0.2, no
# energy term): the target is steps before a fall, which the other damping runs
# traded against speed and hydraulic work. 400k timesteps.
base: ../../configs/train/damping_slope.yaml
name: damping_slope_survive
env:
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0}
total_timesteps: 400000
normalize: {gamma: 0.995}
ppo: {n_steps: 2048, batch_size: 256, gamma: 0.995}
