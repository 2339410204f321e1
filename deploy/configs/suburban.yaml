scenario: suburban  # preset the other keys override
area:
  size_m: 1000  # side of the square area D [0, size]^2
gbs:
  x_m: 500  # GBS x
  y_m: 500  # GBS y
  height_m: 25  # GBS antenna height
  tx_power_dbm: 43  # GBS transmit power
  antenna_gain_dbi: 0  # GBS antenna gain
  power_w: 20  # GBS constant power P_GBS
uav:
  count: 4  # number of UAVs K_U
  min_altitude_m: 80  # corridor floor H_min
  max_altitude_m: 120  # corridor ceiling H_max
  start_radius_m: 100  # take-off: uniform within this horizontal radius of the GBS
  start_altitude_m: 100  # take-off altitude
  tx_power_dbm: 23  # UAV transmit power
  main_lobe_gain_dbi: 10  # G_main
  side_lobe_gain_dbi: -10  # G_side
  half_beamwidth_deg: 45  # Theta_B: main lobe if off-axis angle <= this
  comm_power_w: 5  # P_comm per alive UAV
  max_speed_mps: 30  # V_max
  inertia: 0.5  # beta of the velocity update
  velocity_noise_std_mps: 0.5  # mechanical noise std per axis
  safety_distance_m: 10  # d_safe
  comm_range_m: 500  # R_comm between UAVs
action:
  slow_speed_mps: 10  # +-x/+-y slow target
  fast_speed_mps: 30  # +-x/+-y fast target
  vertical_speed_mps: 5  # +-z target
users:
  count: 140  # number of users M
  distribution: clustered  # clustered: RPGM groups; uniform: Gauss-Markov
  cluster_margin_m: 100  # cluster centres uniform in [margin, size - margin]^2
  cluster_sigma_m: 100  # sigma_c
  group_speed_mps: 10  # RPGM centre speed
  heading_noise_deg: 15  # RPGM heading noise std per slot
  offset_walk_std_m: 1  # per-slot random walk of a user's offset
  offset_limit_sigmas: 3  # offsets kept within this many sigma_c
  gm_memory: 0.8  # Gauss-Markov alpha
  gm_mean_speed_mps: 5  # |v_bar|
  gm_noise_std_mps: 2  # eps std per axis
  max_speed_mps: 15  # user speed cap
  merging_speed_mps: 10  # merging phase: toward the map centre
  evacuation_speed_mps: 15  # evacuation phase: away from the map centre
channel:
  carrier_hz: 2e+09  # f_c
  light_speed_mps: 3e+08  # c
  bandwidth_hz: 2e+07  # B
  noise_psd_dbm_per_hz: -174  # N_0
  noise_figure_db: 7  # receiver NF
  gbs_ref_distance_m: 1  # d0
  gbs_pathloss_exponent: 3.5  # kappa
  gbs_shadowing_std_db: 8  # sigma of the GBS shadowing, drawn per user per episode
  los_a: 9.61  # Al-Hourani a
  los_b: 0.16  # Al-Hourani b
  eta_los_db: 1  # LoS excess loss
  eta_nlos_db: 20  # NLoS excess loss
propulsion:
  blade_profile_power_w: 79.8563  # P0
  induced_power_w: 88.6279  # P_i
  tip_speed_mps: 120  # U_tip
  induced_velocity_mps: 4.03  # v0
  fuselage_drag_ratio: 0.6  # d0
  air_density_kg_m3: 1.225  # rho
  rotor_solidity: 0.05  # s
  rotor_disc_area_m2: 0.503  # A
reward:
  coverage_weight: 3.5  # lambda_cov
  energy_efficiency_weight: 0.1  # lambda_ee
  jain_weight: 0.5  # lambda_jr
  min_rate_weight: 0.5  # lambda_min
  handoff_weight: 0.1  # lambda_ho, times the handoff count C_ho
  handoff_per_user: false  # divide C_ho by M (the first spec's form, for ablations)
  rate_threshold_bps: 1e+06  # R_th
  ee_norm_bps_per_w: 2e+06  # EE_n = min(E_ee / this, 1)
episode:
  slots: 200  # slots per episode T
  slot_s: 1  # slot length dt
failure:
  mode: random  # how UAVs fail during an episode
  probability: 0.5  # random: chance that one UAV fails in an episode
  earliest_slot: 50  # random: first slot a failure may happen
  latest_slot: 150  # random: last slot a failure may happen
  uav: -1  # scheduled: UAV index 0.., -1 = random
  slot: 100  # scheduled: slot of the failure
  count: 1  # UAVs that fail in an episode with failures
  share: 0  # or this share of the fleet (rounded, at least 1); 0: use failure.count
  staggered: false  # random: each failure at its own slot in the window (else all at one)
  recover_after_slots: 0  # a failed UAV comes back this many slots later (0: never)
phase:
  merging_from_episode: 1600  # first episode of the merging phase
  evacuation_from_episode: 3300  # first episode of the evacuation phase
