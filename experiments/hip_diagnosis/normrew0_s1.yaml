# hip-learning control: hip_level unchanged but VecNormalize without reward normalisation
# (norm_obs stays on), seed 1, 100k steps: is the normalisation part of the lunge?
base: ../../configs/train/hip_level.yaml
name: hipdiag_normrew0_s1
seed: 1
total_timesteps: 100000
eval: {freq_steps: 10000, episodes: 3}
checkpoint: {freq_steps: 50000}
normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0, gamma: 0.99}
env: {fall_height: 0.6, action_noise: 0.0}  # hip_level's fall height and action noise before §12's cures
