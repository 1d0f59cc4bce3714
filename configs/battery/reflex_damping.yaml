# The reflex person's battery: the muscle walker, walked by the reflex person with the gains
# tuned for the amputee at 1.1 m/s (configs/reflex/amputee_1.1.json), from its walking start,
# for 20 s while the controller under test sets the hydraulic's damping. The conditions are
# the robustness stage's (level ground, slopes of up to ±3°, rough ground, 20 N·s pushes);
# each walkway is level for its first 6 m, where the walking start (4 s of the scripted
# person at 1.1 m/s) leaves the body at about x = 4.4 m. Not calibrated: the reflex person is
# tuned on level ground only. tests/test_battery.py checks its gains are the committed ones.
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
    G_sol: 0.3704714962781423
    G_sol_ta: 0.3744264850876185
    G_ta: 0.31996636049800004
    l_off_ta: 0.07088521682891834
    G_gas: 1.0329049287419145
    G_vas: 1.0501668534387405
    k_knee_overext: 1.0927860135731795
    knee_off_rad: 0.2476527469485818
    kp_trunk: 2.490231476484009
    kd_trunk: 0.406280974678348
    lean_ref_rad: 0.1774209627743159
    K_glu: 0.2856872259684741
    K_ham: 0.0770615190306988
    K_hfl: 0.2636969654121027
    k_bw: 6.4422134174238055
    delta_s: 1.0628619599855715
    k_lean: 0.4979929945137387
    G_hfl: 0.3016711261755339
    l_off_hfl: 0.31499649659786155
    G_ham_hfl: 0.6461420025539708
    l_off_ham: 4.90800947649336
    G_glu_swing: 0.23695847394244743
    G_ham_swing: 0.07279204763291766
    p_sol: 0.01885982356114363
    p_ta: 0.042295958292352234
    p_gas: 0.002588176172241462
    p_vas: 0.08139112795315435
    p_hip_stance: 0.02110642862509442
    p_hfl_swing: 0.03523248448616444
    p_glu_swing: 0.003645732176623835
    p_ham_swing: 0.07671411719843224
    knee_lock: 0.14910559605142001
conditions:
  level: {}
  # slopes of up to ±3° that change every 1-3 m, after 6 m of level ground
  slopes: {terrain: {kind: slopes, angle_deg: [-3, 3], segment_m: [1, 3], flat_until_m: 6.0}}
  # rough ground: 10 mm rms heights, correlated over 0.3 m, after 6 m of level ground
  rough: {terrain: {kind: rough, rms_m: 0.01, correlation_m: 0.3, flat_until_m: 6.0}}
  # a 20 N·s push at the HAT, forward or backward, at a time drawn from 3-10 s
  push: {push: {impulse_Ns: 20}}
