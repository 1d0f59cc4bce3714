# hip-learning diagnosis: hip_level unchanged, seed 7, 100k steps, denser evaluations
base: ../../configs/train/hip_level.yaml
name: hipdiag_base_s7
seed: 7
total_timesteps: 100000
eval: {freq_steps: 10000, episodes: 3}
checkpoint: {freq_steps: 50000}
env: {fall_height: 0.6, action_noise: 0.0}  # hip_level's fall height and action noise before §12's cures
