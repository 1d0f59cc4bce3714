# Hip torque on level ground, where the passive walker cannot walk (it runs out of
# energy and falls within ~2.5 s). PPO settings after rl-zoo3's BipedalWalker/Walker2d.
# Training episodes end when the hip falls below 0.9 leg lengths (0.773 m): a fall's own
# forward and alive pay otherwise makes a lunge-and-fall the best return PPO finds early,
# and 4 seeds of 5 settled in it (docs/results.md §16). Every training action carries
# Gaussian noise of 0.1 (6 N·m of hip torque): trained without it, the gaits fell in 46 %
# of episodes under that noise (docs/results.md §12). Evaluation keeps the env's fall
# height of 0.6 leg lengths and no noise.
name: hip_level
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
  fall_height: 0.9
  action_noise: 0.1
eval_env: {fall_height: 0.6, action_noise: 0.0}
max_episode_steps: 1000
n_envs: 2
seed: 0
total_timesteps: 1000000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.99}
ppo:
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 25000, episodes: 5}
checkpoint: {freq_steps: 50000}
