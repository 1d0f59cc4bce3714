# Fine-tuning (--init-from runs/hip_damping_gentle) with hip_damping_gentle's reward plus
# a term for the centre of mass's lead over the stance foot (lead_reward_weight 50 /s:
# 0.35 per control step at 7 mm, against the forward term's ~3). hip_damping_gentle's
# strikes are gentle enough (0.49 x M v^2 L/2l) that 0.8 m/s would need ~7 mm of lead
# (scripts/momentum_budget.py), but it leads by 1.7 mm; hip_damping_strides leads by
# 8.6 mm with harder strikes. This asks for both.
# Result (1M steps, 936 s; 20 seeds): no falls, 0.516 m/s, CoT 0.082. The lead rose to
# 8.5 mm as paid for, and the strikes got harder with it (2.09 x, from 0.49 x): the
# speed did not change. Lead and strike loss move together.
name: hip_damping_lead
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 6.0, step_length: 200.0, impact: 20.0, lead: 50.0, energy: 0.5, alive: 0.5}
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
