# A second fine-tune (--init-from runs/hip_damping_strides) with 5x the step-length
# shaping (w_step = 1000 /m^2): hip_damping_strides lengthened the steps from 0.225 to
# 0.28 m and reached 0.535 m/s; at one speed the term now pays about as much per
# metre as the forward term.
base: ../../configs/train/hip_damping.yaml
name: hip_damping_strides2
env:
  fall_height: 0.6  # hip_damping's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 1000.0, energy: 0.5, alive: 0.5}
total_timesteps: 1500000
normalize: {gamma: 0.995}
ppo: {gamma: 0.995}
checkpoint: {freq_steps: 100000}
