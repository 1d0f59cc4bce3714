# hip_damping with training episodes that end when the hip falls below 0.9 leg lengths
# (0.773 m), evaluated as hip_damping is (level ground, fall height 0.6, the same reward):
# hip_level's cure (docs/results.md §16) on the hip+damping action, as a sweep
# of its own:
#   python train/sweep.py --config experiments/configs/hip_damping_fall09.yaml --seeds 5
base: ../../configs/train/hip_damping.yaml
name: hip_damping_fall09
env: {fall_height: 0.9, action_noise: 0.0}
eval_env: {slope_deg: 0.0, fall_height: 0.6, reward_weights: {forward: 1.0, energy: 1.0, alive: 0.5}}
