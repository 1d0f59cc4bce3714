# damping_slope_steps trained on slopes drawn per episode from 2.25-2.75 degrees (the
# 2.5-degree policy walks at 2.25 and 2.5 but falls at 2.75, as constant damping does),
# evaluated at 2.5 degrees as damping_slope. One decision per walking step.
base: ../../configs/train/damping_slope_steps.yaml
name: damping_slopes_steps
env:
  slope_deg: [2.25, 2.75]
eval_env: {slope_deg: 2.5}
total_timesteps: 100000
