# Stage 5 of the slope continuation (experiments/hip_slope_continuation.sh): stage 4's
# policy fine-tuned on slopes [0.0, 0.5] degrees, evaluated at the lowest.
base: stage4.yaml
name: hip_slope_continuation_5
env:
  slope_deg: [0.0, 0.5]
