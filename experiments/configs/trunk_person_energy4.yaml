# The small residual with the clearance charge (trunk_person_clearance10.yaml) and twice
# the work charge: energy at weight 4. Over 10 s of the scripted person's gait at 0.8 m/s
# the speed term costs 161 at weight 2 and the energy term 116 (docs/results.md §15), and
# the trained person tracks speed within 0.03 m/s RMS against a target of 0.1 while
# doing up to 1.8 % more work per metre than the scripted person at 0.9 m/s: at weight 4
# the work charge is the larger of the two.
base: trunk_person_clearance10.yaml
name: trunk_person_energy4
env:
  reward_weights: {forward: 0.0, energy: 4.0, alive: 1.0, speed_tracking: 2.0, step_symmetry: 2.0,
                   toe_clearance: 10.0}
