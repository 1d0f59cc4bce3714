# A second fine-tune (--init-from runs/hip_damping_gentle) for speed: forward weight 10,
# step-length shaping 400 /m^2, half the energy weight, the same impact charge.
# hip_damping_gentle's strikes lose 0.49 x M v^2 L/2l of angular momentum (the other
# gaits 0.89-2.42), so at that loss 0.8 m/s would need a centre-of-mass lead of ~7 mm
# (scripts/momentum_budget.py), less than hip_damping_strides holds (8.6 mm).
# Result (1M steps, 874 s; 20 seeds): 10 % falls, 0.532 m/s, CoT 0.080: hip_damping_strides'
# speed at 70 % of its cost, with strikes at 0.78 x and a lead of 3.4 mm.
name: hip_damping_gentle_fast
env:
  model: amputee_walker
  action_mode: hip+damping
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 10.0, step_length: 400.0, impact: 20.0, energy: 0.25, alive: 0.5}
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
