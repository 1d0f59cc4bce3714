# Fine-tuning (--init-from runs/hip_damping) with hip_damping_strides' speed reward and a
# charge for the kinetic energy each heel strike takes (impact_loss_weight 20: about
# 15 % of the forward term at hip_damping_strides' gait, whose strikes take 12.8 J/s
# against hip_damping's 3.3). scripts/momentum_budget.py: hip_damping loses half as much
# angular momentum per strike as the other gaits (0.89 against 1.55-2.42 x M v^2 L/2l),
# and hip_damping_strides, fine-tuned from it for speed, lost that. An attempt at
# 0.8 m/s by keeping the strikes gentle while the speed rises.
# Result (1M steps, 905 s; 20 seeds): no falls, 0.497 m/s, CoT 0.058 (half of
# hip_damping_strides' 0.112), strikes losing 0.49 x M v^2 L/2l, but the centre of mass
# leads the stance foot by only 1.7 mm: gentler strikes, and no faster. With
# --action-noise 0.1 it falls in 95 % of episodes.
name: hip_damping_gentle
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, step_length: 200.0, impact: 20.0, energy: 0.5, alive: 0.5}
  max_hip_torque: 60.0
  damping_bounds: [0.0, 3000.0]
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 1000000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.995}
ppo:
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}
eval: {freq_steps: 50000, episodes: 5}
checkpoint: {freq_steps: 100000}
