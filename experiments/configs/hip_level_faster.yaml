# hip_level with a 6x forward weight and half the energy weight, fine-tuned from
# runs/hip_level_fast (--init-from); an attempt at the 0.8 m/s target, since the
# hip_level policy walks safely but slowly (0.44 m/s). Hip torque on level ground.
base: ../../configs/train/hip_level.yaml
name: hip_level_faster
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, energy: 0.5, alive: 0.5}
total_timesteps: 300000
