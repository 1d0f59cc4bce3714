# Stage 4 of the slope continuation (experiments/hip_slope_continuation.sh): stage 3's
# policy fine-tuned on slopes [0.0, 1.0] degrees, evaluated at the lowest.
base: stage3.yaml
name: hip_slope_continuation_4
env:
  slope_deg: [0.0, 1.0]
eval_env: {slope_deg: 0.0}
