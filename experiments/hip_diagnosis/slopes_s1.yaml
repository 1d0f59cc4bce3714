# hip-learning screening: slopes drawn per episode from 0-2.25 deg in training (the passive walker walks at the top), evaluated on level ground
base: ../../configs/train/hip_level.yaml
name: hipdiag_slopes_s1
seed: 1
total_timesteps: 100000
eval: {freq_steps: 10000, episodes: 3}
checkpoint: {freq_steps: 10000}
env: {fall_height: 0.6, slope_deg: [0.0, 2.25], action_noise: 0.0}
eval_env: {slope_deg: 0.0, fall_height: 0.6, reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}}
