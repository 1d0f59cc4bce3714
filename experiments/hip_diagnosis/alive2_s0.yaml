# hip-learning screening: alive bonus 2.0 per step (a step survived outweighs a lunge's forward pay)
base: ../../configs/train/hip_level.yaml
name: hipdiag_alive2_s0
seed: 0
total_timesteps: 100000
eval: {freq_steps: 10000, episodes: 3}
checkpoint: {freq_steps: 10000}
env: {fall_height: 0.6, reward_weights: {forward: 1.0, energy: 1.0, alive: 2.0}, action_noise: 0.0}
eval_env: {slope_deg: 0.0, fall_height: 0.6, reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}}
