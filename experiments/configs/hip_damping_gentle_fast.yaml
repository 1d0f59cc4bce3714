# A second fine-tune (--init-from runs/hip_damping_gentle) for speed: forward weight 10,
# step-length shaping 400 /m^2, half the energy weight, the same impact charge.
# hip_damping_gentle's strikes lose 0.49 x M v^2 L/2l of angular momentum (the other
# gaits 0.89-2.42), so at that loss 0.8 m/s would need a centre-of-mass lead of ~7 mm
# (experiments/momentum_budget.py), less than hip_damping_strides holds (8.6 mm).
base: ../../configs/train/hip_damping.yaml
name: hip_damping_gentle_fast
env:
  fall_height: 0.6  # hip_damping's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 10.0, step_length: 400.0, impact: 20.0, energy: 0.25, alive: 0.5}
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
checkpoint: {freq_steps: 100000}
