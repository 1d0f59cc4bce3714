# The learned knee (configs/train/trunk_damping.yaml) with four times its step-time
# asymmetry charge: step_symmetry at weight 20, where weight 5 leaves the shipped
# policy's mean |SI| at 7.8 % against the best fixed damping's 5.4 % (docs/results.md
# §14). At weight 20 a heel strike at an SI of 8 % costs 1.6, about 3 a second at 1.8
# heel strikes a second, against survival's 50 a second (50 control steps at 1 each); a
# stiff knee's SI of about 100 % would cost about 36 a second, still under the survival
# pay, so a fall never pays more than walking on. Ground, pushes and randomisation as the reference
# config's.
base: ../../configs/train/trunk_damping.yaml
name: trunk_damping_symmetric20
env:
  reward_weights: {forward: 0.2, energy: 0.0, alive: 1.0, step_symmetry: 20.0}
