# Stage 2 of the slope continuation (experiments/hip_slope_continuation.sh): stage 1's
# policy fine-tuned on slopes [1.0, 2.0] degrees, evaluated at the lowest.
base: stage1.yaml
name: hip_slope_continuation_2
env:
  slope_deg: [1.0, 2.0]
eval_env: {slope_deg: 1.0}
