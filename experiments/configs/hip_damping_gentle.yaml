# Fine-tuning (--init-from runs/hip_damping) with hip_damping_strides' speed reward and a
# charge for the kinetic energy each heel strike takes (reward weight impact 20: about
# 15 % of the forward term at hip_damping_strides' gait, whose strikes take 12.8 J/s
# against hip_damping's 3.3). experiments/momentum_budget.py: hip_damping loses half as much
# angular momentum per strike as the other gaits (0.89 against 1.55-2.42 x M v^2 L/2l),
# and hip_damping_strides, fine-tuned from it for speed, lost that. An attempt at
# 0.8 m/s by keeping the strikes gentle while the speed rises.
base: ../../configs/train/hip_damping.yaml
name: hip_damping_gentle
env:
  fall_height: 0.6  # hip_damping's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 200.0, impact: 20.0, energy: 0.5, alive: 0.5}
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
checkpoint: {freq_steps: 100000}
