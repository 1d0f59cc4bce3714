# hip_damping with both of hip_level's cures (docs/results.md §12, §16): training episodes
# end with the hip below 0.9 leg lengths, and every training action carries Gaussian noise
# of 0.1 in its [-1, 1] units (6 N·m of hip torque, 150 N·s/m of damping); evaluated as
# hip_damping is (level ground, fall height 0.6, the same reward), without the noise.
# The hip+damping sweep of docs/results.md §12:
#   python train/sweep.py --config experiments/configs/hip_damping_noise.yaml --seeds 5
base: hip_damping_fall09.yaml
name: hip_damping_noise
env: {action_noise: 0.1}
eval_env: {action_noise: 0.0}
