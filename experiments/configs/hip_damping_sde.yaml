# hip_damping with generalized state-dependent exploration (gSDE: Raffin, Kober & Stulp
# 2022, CoRL, PMLR 164:1634; rl-zoo3 uses it for PyBullet walkers): the exploration
# noise is a function of the state, redrawn every 4 control steps, instead of white
# noise at 50 Hz. The PPO gaits are fragile to white action noise (evaluated with
# --action-noise 0.1, i.e. 6 N m, most episodes fall), so white exploration noise may
# keep PPO from the faster gaits it would have to try. A/B against hip_damping: same
# reward, steps and seed.
base: ../../configs/train/hip_damping.yaml
name: hip_damping_sde
env:  # hip_damping's fall height and action noise before §12's cures
  fall_height: 0.6
  action_noise: 0.0
ppo:
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -3.0
