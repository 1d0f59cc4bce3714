# hip_level trained under the disturbance it is judged under: Gaussian noise of 0.1 in the
# action's units (6 N·m of hip torque at the 60 N·m limit) on every training action,
# none in evaluation. Issue 39's robustness cure (docs/results.md §16):
#   python train/sweep.py --config experiments/configs/hip_level_noise.yaml --seeds 5
base: ../../configs/train/hip_level.yaml
name: hip_level_noise
env: {action_noise: 0.1}
eval_env: {action_noise: 0.0}
