# hip-learning screening: terminate at hip below 0.9 leg lengths in training (cuts the forward pay of the fall itself)
base: ../../configs/train/hip_level.yaml
name: hipdiag_fall09_s8
seed: 8
total_timesteps: 100000
eval: {freq_steps: 10000, episodes: 3}
checkpoint: {freq_steps: 10000}
env: {fall_height: 0.9, action_noise: 0.0}
eval_env: {slope_deg: 0.0, fall_height: 0.6, reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}}
