# Fine-tuning (--init-from runs/hip_damping_gentle) with hip_damping_gentle's reward plus
# a term for the centre of mass's lead over the stance foot (reward weight lead 50:
# 0.35 per control step at 7 mm, against the forward term's ~3). hip_damping_gentle's
# strikes are gentle enough (0.49 x M v^2 L/2l) that 0.8 m/s would need ~7 mm of lead
# (experiments/momentum_budget.py), but it leads by 1.7 mm; hip_damping_strides leads by
# 8.6 mm with harder strikes. This asks for both.
base: ../../configs/train/hip_damping.yaml
name: hip_damping_lead
env:
  fall_height: 0.6  # hip_damping's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 200.0, impact: 20.0, lead: 50.0, energy: 0.5, alive: 0.5}
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
checkpoint: {freq_steps: 100000}
