# A second fine-tune with step-length shaping, 5x stronger (w_step = 1000 /m^2),
# from runs/hip_level_strides (--init-from): at w_step = 200 the steps stayed at
# 0.23 m. At one speed the term now pays about as much per metre as the forward term.
base: ../../configs/train/hip_level.yaml
name: hip_level_strides2
env:
  fall_height: 0.6  # hip_level's fall height and action noise before §12's cures
  action_noise: 0.0
  reward_weights: {forward: 6.0, step_length: 1000.0, energy: 0.5, alive: 0.5}
total_timesteps: 300000
