# Stage 6 of the slope continuation (experiments/hip_slope_continuation.sh): stage 5's
# policy fine-tuned on slopes 0.0 degrees, evaluated at the lowest.
base: stage5.yaml
name: hip_slope_continuation_6
env: {slope_deg: 0.0}
total_timesteps: 300000
