# Stage 1 of the slope continuation (experiments/hip_slope_continuation.sh): stage 0's
# policy fine-tuned on slopes [1.5, 2.5] degrees, evaluated at the lowest.
base: stage0.yaml
name: hip_slope_continuation_1
env:
  slope_deg: [1.5, 2.5]
total_timesteps: 250000
eval_env: {slope_deg: 1.5}
