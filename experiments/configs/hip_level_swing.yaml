# Hip torque on level ground through a PD hip swing controller whose parameters
# (swing target angle, stiffness, damping, early-swing push) the policy chooses once per
# walking step (controller: hip_swing, decision: heel_strike;
# amputee_gym/env/step_decisions.py). The swing target sets where the foot lands: a
# direct action on step length, which every 50 Hz hip policy kept at 0.19-0.28 m.
# Per-step decisions are what made the damping policy work (damping_slope_steps).
# hip_level's reward weights, alive 1.0: with forward 3 and alive 0.5 the policy
# collapsed in 30k decisions into one held decision and a fall (a lunge, ~2 s); so
# did forward 1 / alive 1 with summed rewards, since PPO discounts per decision and a
# decision held 100 control steps with no heel strike collects 4x a walking step's
# reward. heel_strike_mean averages each decision's rewards instead.
name: hip_level_swing
decision: heel_strike_mean
controller: hip_swing
env:
  model: amputee_walker
  action_mode: hip
  slope_deg: 0.0
  control_dt: 0.02
  reward_weights: {forward: 1.0, energy: 1.0, alive: 1.0}
  max_hip_torque: 60.0
  reset_noise_scale: 0.002
max_episode_steps: 1000
n_envs: 8
envs_per_worker: 4
pin_workers: true
seed: 0
total_timesteps: 100000
normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0, gamma: 0.98}
ppo:
  n_steps: 64
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5
eval: {freq_steps: 4000, episodes: 10}
checkpoint: {freq_steps: 10000}
