# Default scenario: the paper's simulation (Section IV) with the corrections and choices of derivation note D18, D20.
# Units SI. Every choice the paper leaves open is marked [ours].
name: paper_printed
description: >
  The paper's PRINTED bounds (Mlo_f = 1.0): must be rejected (f_d - Mlo_f = 0 is not > f_min).
 
  Paper scenario (derivation note D20): quadratic contact k=300 N/m^2, f(0)=0.45 N, f_d=1 N,
  f in [0.2, 1.8] N, Mlo_f = 0.7 (derivation note D18), rho = 0.5, R_d = I, current 0.1 sin(pi t/25) m/s
  on x, y, z of {I}, 5 % F/T noise, 60 s. In-plane reference: slow figure-8 [ours].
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
  k_range: [240.0, 360.0]    # as paper.yaml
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
  M_lo: [1.0, 0.1, 0.1, 0.3, 0.2, 0.2]
  M_hi: [0.5, 0.1, 0.1, 0.3, 0.2, 0.2]
trajectory:                  # [ours] figure-8 (Gerono) around the initial contact point
  type: figure8
  amplitude: [0.03, 0.02]    # m along (t1, t2): well inside the 0.1 m position bounds
  period: 40.0               # s  -> peak in-plane speed ~ 5 mm/s
  ramp: 5.0                  # s, C1 amplitude ramp so that p_d_dot(0) = 0
  R_d_IE: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
current:
  amplitude: [0.1, 0.1, 0.1] # m/s (paper)
  omega: 0.12566370614359174 # pi/25 rad/s (paper)
design:                      # what the controller is designed for (derivation note D30): never the run's true current
  current_max: [0.15, 0.15, 0.15]   # [ours] m/s per {I} axis: the paper's 0.1 m/s current with 50 % margin
  model_error: 0.2           # [ours] the true plant's damping and added mass are 20 % / 10 % off the nominal
  restoring_error: [1.0, 0.5]  # [ours] N, N m: the true plant's net buoyancy is 0.54 N off, its CB 2 mm
sensor:
  noise_rel: 0.05            # 5 % std Gaussian (paper) on every F/T component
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
  delta_bar: [3.8, 3.0, 7.4, 0.5, 0.5, 0.5, 0.015, 0.01, 0.008, 0.0001]  # as paper.yaml (derivation note D8)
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
