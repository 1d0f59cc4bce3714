# The small residual (trunk_person_small_residual.yaml) with a price on a low swing and
# a longer horizon:
# - the toe_clearance term charges each swing whose mid-swing clearance is under 15 mm
#   (1 − h / 15 mm, weight 2: a prosthetic swing at 8 mm costs about as much as the work
#   term pays for a 10 % saving over the same second), where the reference config's
#   residual saves work by lowering the prosthetic swing (docs/results.md §15);
# - a discount of 0.995 per 20 ms control step (a horizon of about 4 s, against 2 s at
#   0.99), so that the fall a push causes a second or two later weighs on the actions
#   that led to it.
base: trunk_person_small_residual.yaml
name: trunk_person_clearance
env:
  reward_weights: {forward: 0.0, energy: 2.0, alive: 1.0, speed_tracking: 2.0, step_symmetry: 2.0,
                   toe_clearance: 2.0}
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
