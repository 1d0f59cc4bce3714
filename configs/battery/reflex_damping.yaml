# The reflex person's battery: the muscle walker, walked by the reflex person with the gains
# tuned for the amputee at 1.1 m/s by the robustness stage (configs/reflex/amputee_1.1_robust.json,
# on these conditions' kinds from seeds none of this battery's own), from its walking start,
# for 20 s while the controller under test sets the hydraulic's damping. The conditions are
# the robustness stage's (level ground, slopes of up to ±3°, rough ground, 20 N·s pushes);
# each walkway is level for its first 6 m: the walking start (the scripted person's sound
# heel strike after 4 s at 1.1 m/s) leaves every contact at x = 4.9-5.0 m. Not calibrated.
# tests/test_battery.py checks its gains are the committed ones.
name: reflex_damping
about: >-
  the reflex person at 1.1 m/s on level ground, slopes of up to ±3°, rough ground and
  20 N·s pushes; 50 episodes of 20 s per condition
episodes: 50
seconds: 20
seed: 60000
env:
  model: amputee_walker_muscle
  person: reflex
  start: walking
  target_speed_m_s: 1.1
  reflex_gains:
    G_sol: 0.17655019521014428
    G_sol_ta: 0.26620842987546034
    G_ta: 0.3631090808339926
    l_off_ta: 0.10538173630498889
    G_gas: 1.1466629135188353
    G_vas: 1.3348449110610847
    k_knee_overext: 1.1271101153833392
    knee_off_rad: 0.2389532193909517
    kp_trunk: 2.0355956351245394
    kd_trunk: 0.6121761462920989
    lean_ref_rad: 0.18682131055890241
    K_glu: 0.2523909661144842
    K_ham: 0.12759483449958703
    K_hfl: 0.30254815969842996
    k_bw: 7.425611378855537
    delta_s: 2.1335639406561397
    k_lean: 0.42298500052352506
    G_hfl: 0.15922737360741251
    l_off_hfl: 0.15789415555207728
    G_ham_hfl: 0.9593653116183005
    l_off_ham: 3.8577721831040686
    G_glu_swing: 0.4078546111111195
    G_ham_swing: 0.054204592796988756
    p_sol: 0.027914521206888154
    p_ta: 0.039214854419273394
    p_gas: 0.006996209393166982
    p_vas: 0.07677837351124628
    p_hip_stance: 0.016827767825352998
    p_hfl_swing: 0.03126579054450123
    p_glu_swing: 0.004353266331370639
    p_ham_swing: 0.0520641884269208
    knee_lock: 0.15279278073495184
conditions:
  level: {}
  # slopes of up to ±3° that change every 1-3 m, after 6 m of level ground
  slopes: {terrain: {kind: slopes, angle_deg: [-3, 3], segment_m: [1, 3], flat_until_m: 6.0}}
  # rough ground: 10 mm rms heights, correlated over 0.3 m, after 6 m of level ground
  rough: {terrain: {kind: rough, rms_m: 0.01, correlation_m: 0.3, flat_until_m: 6.0}}
  # a 20 N·s push at the HAT, forward or backward, at a time drawn from 3-10 s
  push: {push: {impulse_Ns: 20}}
