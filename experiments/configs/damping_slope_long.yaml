# damping_slope, longer and with less noisy updates: 2048-step rollouts per env,
# batches of 256, gamma 0.995 (a fall 5 s ahead still counts), 800k timesteps.
# The 300k run of damping_slope.yaml (gamma 0.99) did not beat the best fixed damping.
base: ../../configs/train/damping_slope.yaml
name: damping_slope_long
total_timesteps: 800000
normalize: {gamma: 0.995}
ppo: {n_steps: 2048, batch_size: 256, gamma: 0.995}
