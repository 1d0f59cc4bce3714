# The small residual (trunk_person_small_residual.yaml) with a clearance charge large
# enough to count: the toe_clearance term at weight 10 (1 − h / 15 mm per swing under
# 15 mm), about a quarter of the energy term's size for the scripted person's gait at
# 0.8 m/s, where weight 2 was about 5 % and did not raise the swing
# (trunk_person_clearance.yaml, docs/results.md §15); the discount stays 0.99.
base: trunk_person_small_residual.yaml
name: trunk_person_clearance10
env:
  reward_weights: {forward: 0.0, energy: 2.0, alive: 1.0, speed_tracking: 2.0, step_symmetry: 2.0,
                   toe_clearance: 10.0}
