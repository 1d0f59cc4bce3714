# Stage 3 of the slope continuation (experiments/hip_slope_continuation.sh): stage 2's
# policy fine-tuned on slopes [0.5, 1.5] degrees, evaluated at the lowest.
base: stage2.yaml
name: hip_slope_continuation_3
env:
  slope_deg: [0.5, 1.5]
eval_env: {slope_deg: 0.5}
