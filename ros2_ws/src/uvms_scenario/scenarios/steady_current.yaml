# Scenario v2: a steady current with gusts instead of the paper's sinusoid. paper.yaml with [steady]
#   lines: v_current_I = [0.1, 0.05, 0] m/s + first-order Gauss-Markov gusts (std [0.02, 0.02, 0.01] m/s,
#   correlation time 5 s, seed 11); delta_bar as in paper.yaml (it covers the current's peak |bias| +
#   3 std per axis, checked by the loader).
name: steady_current
description: >
  Paper scenario in a steady current [0.1, 0.05, 0] m/s with Gauss-Markov gusts [steady].
duration: 60.0
seed: 7
rates:
  physics_dt: 0.001          # plant integration step, s
  controller_hz: 100.0       # torque QP layer (paper: 100 Hz)
  kinematic_hz: 100.0        # kinematic CBF layer [ours]
contact:
  law: quadratic
  k: 300.0                   # true stiffness (paper), N/m^2
  k_hat: 270.0               # controller's estimate, 10 % low [ours] (derivation note D11: estimate in nominal only)
  k_range: [240.0, 360.0]    # [ours] the controller is designed for k within +-20 % of the true 300
  dphi_lo: 13.0              # Phi' = 2 sqrt(k f) >= 2 sqrt(240*0.2) = 13.9 for k in [240,360], f >= 0.2
  dphi_hi: 52.0              # Phi' <= 2 sqrt(360*1.8) = 50.9
  friction: 0.0
  plane:
    p_s_I: auto              # plane through the EE position at plant.q_guess (EE then pushed in to f0)
    n_s_I: [1.0, 0.0, 0.0]   # paper: x of {I} normal to the surface, pointing inward
    t1_I: [0.0, 1.0, 0.0]    # e_y along y of {I}
    t2_I: [0.0, 0.0, 1.0]    # e_z along z of {I}
force:
  f0: 0.45
  f_d: 1.0
  f_min: 0.2
  f_max: 1.8
bounds:                      # [f, y, z, o1, o2, o3]
  M_lo: [0.7, 0.1, 0.1, 0.3, 0.2, 0.2]
  M_hi: [0.5, 0.1, 0.1, 0.3, 0.2, 0.2]
trajectory:                  # [ours] figure-8 (Gerono) around the initial contact point
  type: figure8
  amplitude: [0.03, 0.02]    # m along (t1, t2): well inside the 0.1 m position bounds
  period: 40.0               # s  -> peak in-plane speed ~ 5 mm/s
  ramp: 5.0                  # s, C1 amplitude ramp so that p_d_dot(0) = 0
  R_d_IE: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
current:
  amplitude: [0.0, 0.0, 0.0]   # [steady]
  bias: [0.1, 0.05, 0.0]       # [steady] m/s
  gusts: {std: [0.02, 0.02, 0.01], tau: 5.0, seed: 11}   # [steady]
  omega: 0.12566370614359174 # pi/25 rad/s (paper)
design:                      # what the controller is designed for (derivation note D30): never the run's true current
  current_max: [0.2, 0.15, 0.1]   # [ours] m/s per {I} axis: the bias + 3 gust std (0.16, 0.11, 0.03) with margin
  gust_std: [0.02, 0.02, 0.01]    # m/s, the site's gusts as surveyed
  gust_tau: 5.0
  model_error: 0.2           # [ours] the true plant's damping and added mass are 20 % / 10 % off the nominal
  restoring_error: [1.0, 0.5]  # [ours] N, N m: the true plant's net buoyancy is 0.54 N off, its CB 2 mm
sensor:
  noise_rel: 0.05            # paper "5 % standard deviation", read as: std = 5 % of a FIXED scale
                             # (uvms_model.sensor.FTSensor: force_scale = f_d = 1 N -> 0.05 N on each force
                             # component, 0.05 N x 0.12 m lever on each torque), NOT 5 % of each component
                             # (that would vanish on the ~0 tangential components and at contact loss)
  noise_abs: 0.0
kinematic:
  cbf_enabled: true
  gamma: 0.5                 # [ours] e_dot_c = -gamma e
  alpha: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # [ours] linear class-K gains
  force_filter_tau: 0.0      # raw measured force
  w_vehicle_lin: 10.0        # [ours] pseudo-inverse weights: vehicle motion costs more than arm motion
  w_vehicle_ang: 20.0
  w_arm: 1.0
  damping: 1.0e-4
  k_joint_limit: 0.05
  k_manip: 0.0               # off: numerical gradient needs 4 extra Jacobians per step
  k_level: 0.5
  zeta_r_dot_tau: 0.05
  joint_min: [-1.5, -0.5, -0.5, 0.0708]   # [ours] window around the nominal posture (model joint zero != vendor SDK zero)
  joint_max: [1.5, 1.5, 1.5, 3.0708]
dynamic:
  K_v: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]   # [ours] 1/s
  K_i: [25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0, 25.0]   # [ours] 1/s^2 (critically damped with K_v)
  sigma_max: 0.2
  rho: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]    # paper
  # [steady] per-DOF |delta_i| at the contact posture for the current's peak [0.16, 0.11, 0.03] m/s
  # (|bias| + 3 gust std): true-plant drag [7.04, 3.30, 1.46] N plus the 0.54 N buoyancy mismatch in heave,
  # link drag moments [0.017, 0.008, 0.001, 0] N m, rounded up
  delta_bar: [7.5, 3.6, 2.2, 0.5, 0.5, 0.5, 0.02, 0.01, 0.008, 0.0001]
  velocity_cbf: {enabled: true, alpha: 5.0}
  energy_cbf: {enabled: true, alpha: 5.0, gamma_d: 1.0, eta: 50.0}
  slack_weight: 1.0            # quadratic slack weight
  slack_weight_linear: 1.0e+3  # linear (exact-penalty) slack weight; tuned for OSQP convergence
  actuator_limits: true
  joint_effort_max: 9.0
  controller_knows_current: false
  osqp: {eps_abs: 1.0e-8, eps_rel: 1.0e-8, max_iter: 10000, polishing: true}
  residual_tol: 1.0e-6
plant:
  q_guess: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 0.5, 1.5707963267948966]  # model nominal posture (R_BE = I)
  nominal_params_file: default
  true_params_file: perturbed
  nominal_overrides: {}
  true_overrides: {}
