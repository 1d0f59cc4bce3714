# The person's residual (configs/train/trunk_person.yaml) with a third of its
# authority: a residual entry of ±1 adds 10 % of each muscle's isometric limit
# (residual_fraction 0.1, against 0.3), where scaling the reference policy's residual
# at evaluation showed the falls growing with its authority (docs/results.md §15).
# Trained on rough ground (0-20 mm rms drawn per episode, correlated over 0.3 m) with a
# push of up to 50 N·s, the battery's push, in every episode; the reward as the
# reference config's.
base: ../../configs/train/trunk_person.yaml
name: trunk_person_small_residual
env:
  residual_fraction: 0.1
  push: {impulse_Ns: [0.0, 50.0]}
  terrain: {kind: rough, rms_m: [0.0, 0.02], correlation_m: 0.3}
