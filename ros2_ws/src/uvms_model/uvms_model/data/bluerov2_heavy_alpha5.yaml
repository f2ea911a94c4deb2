# Nominal parameters: BlueROV2 Heavy + Reach Alpha 5 (4 rotary joints + jaw) UVMS.
# Units SI (m, kg, s, rad). Every number carries its source in a trailing comment.
# Sources:
#   [vB22]  von Benzon et al. 2022, "An Open-Source Benchmark Simulator: Control of a BlueROV2
#           Underwater Robot", J. Mar. Sci. Eng., Table A1 (heavy configuration).
#   [RA7]   Reach Robotics, "Reach Alpha MKII Kinematic and Dynamic Properties" V7 (Aug 2022).
#   [Kol22] Kolano, Palmer, Davidson, "The Coupling Effect", arXiv 2209.13577.
#   [T200]  Blue Robotics T200 public performance data (2019), 16 V.
#   [ours]  project choice, documented here and in README.md.
# Fossen convention in the literature: added mass / damping derivatives are negative. This file stores
# POSITIVE magnitudes (e.g. added_mass = -[X_udot, ...]); the loader validates that they are >= 0.

environment:
  rho: 1000.0        # [ours] kg/m^3, FRESH water (test tank); set 1025 for sea water via overrides
  g: 9.81            # [ours] m/s^2, gravity along +z of {I} (z down)

vehicle:
  mass: 13.5                       # [vB22] kg
  # Displaced volume. [vB22] gives 0.0134 m^3 for the bare heavy vehicle. The real vehicle is trimmed
  # (foam/ballast) to be ~neutral WITH its payload. [ours]: V chosen so that the whole UVMS
  # (vehicle 13.5 kg + arm 1.272 kg = 14.772 kg, arm volume 0.573 L) displaces 14.793 kg of fresh water,
  # i.e. net buoyancy +0.21 N (very slightly positive, vehicle surfaces slowly if unpowered).
  volume: 0.01422                  # [ours] m^3 (trimmed; [vB22] bare vehicle: 0.0134)
  r_g_B: [0.0, 0.0, 0.0]           # [vB22] m, centre of gravity in {B}
  r_b_B: [0.0, 0.0, -0.01]         # [vB22] m, centre of buoyancy in {B} (above CG, z down)
  inertia_diag: [0.26, 0.23, 0.37] # [vB22] kg m^2, Ix, Iy, Iz about CG, products neglected
  added_mass: [6.36, 7.12, 18.68, 0.189, 0.135, 0.222]   # [vB22] -[X_udot,Y_vdot,Z_wdot,K_pdot,M_qdot,N_rdot] (kg, kg m^2)
  linear_damping: [13.7, 0.0, 33.0, 0.0, 0.8, 0.0]        # [vB22] -[X_u,Y_v,Z_w,K_p,M_q,N_r] (N s/m, N m s/rad)
  quadratic_damping: [141.0, 217.0, 190.0, 1.19, 0.47, 1.5] # [vB22] -[X_u|u|,...,N_r|r|] (N s^2/m^2, N m s^2/rad^2)

thrusters:
  # [vB22] geometry, {B} frame, metres. Column i of B = [d_i; r_i x d_i].
  # Vertical thrusters T5..T8: [vB22] lists direction (0,0,-1) (thrust pushes the vehicle UP, i.e. -z_B);
  # [ours] sign decision: we keep (0,0,-1) for all four (propeller handedness is compensated in the ESC
  # so that a positive command always produces thrust along d_i). Positive thrust = along d_i.
  positions_B:
    - [0.156, 0.111, 0.085]    # T1 [vB22]
    - [0.156, -0.111, 0.085]   # T2 [vB22]
    - [-0.156, 0.111, 0.085]   # T3 [vB22]
    - [-0.156, -0.111, 0.085]  # T4 [vB22]
    - [0.12, 0.218, 0.0]       # T5 [vB22]
    - [0.12, -0.218, 0.0]      # T6 [vB22]
    - [-0.12, 0.218, 0.0]      # T7 [vB22]
    - [-0.12, -0.218, 0.0]     # T8 [vB22]
  directions_B:
    - [0.70710678, -0.70710678, 0.0]   # T1 [vB22]
    - [0.70710678, 0.70710678, 0.0]    # T2 [vB22]
    - [-0.70710678, -0.70710678, 0.0]  # T3 [vB22]
    - [-0.70710678, 0.70710678, 0.0]   # T4 [vB22]
    - [0.0, 0.0, -1.0]                 # T5 [vB22]/[ours] sign
    - [0.0, 0.0, -1.0]                 # T6 [vB22]/[ours] sign
    - [0.0, 0.0, -1.0]                 # T7 [vB22]/[ours] sign
    - [0.0, 0.0, -1.0]                 # T8 [vB22]/[ours] sign
  f_max: 51.4    # [T200] N, max forward thrust at 16 V
  f_min: -39.9   # [T200] N, max reverse thrust at 16 V

arm:
  # Mount of the arm base frame {A} (= DH frame "-1") in {B}: position [Kol22]; orientation [ours]:
  # base rotation axis z_A along x_B (arm points forward), x_A along z_B (down), y_A = z_A x x_A = y_B... 
  # rotation given as a 3x3 matrix R_BA (columns = axes of {A} in {B}).
  mount_p_B: [0.255, -0.10965, 0.005]   # [Kol22] m
  mount_R_BA:                           # [ours] columns x_A=(0,0,1), y_A=(0,-1,0)... see README
    - [0.0, 0.0, 1.0]
    - [0.0, -1.0, 0.0]
    - [1.0, 0.0, 0.0]
  # Standard DH rows [d (m), theta_offset (rad), a (m), alpha (rad)] [RA7]; theta_c = atan(40/145.3) = 0.2686
  # joint j rotates about z of DH frame j-1 by q_m[j] + theta_offset.
  dh:
    - [0.0462, 3.14159265358979, 0.020, 1.5707963267949]      # link 0 [RA7]: theta0 + pi
    - [0.0, -1.30219632679490, 0.150705, 3.14159265358979]    # link 1 [RA7]: theta1 + theta_c - pi/2
    - [0.0, -1.30219632679490, 0.020, -1.5707963267949]       # link 2 [RA7]: theta2 + theta_c - pi/2
    - [-0.180, 1.5707963267949, 0.0, 1.5707963267949]         # link 3 [RA7]: theta3 + pi/2
    - [0.0, -1.5707963267949, 0.0, 0.0]                       # link 4 [RA7]: fixed, -pi/2
  # Bodies [RA7]: body 0 = base housing (fixed to the vehicle), body k (k=1..4) moves with joint k-1.
  # [ours] frame reading of [RA7]: body k's COM/COB/inertia are expressed in the frame located at the
  # origin of DH frame k-2 (base frame {A} for k=1), rotated about its z by (q_m[k-1] + theta_offset),
  # i.e. the joint frame before the d/a/alpha part (checked: upper-arm COM at +73.6 mm along x = half
  # of a1 = 150.7 mm; jaws COM at -100.9 mm along the wrist axis). Body 0 is expressed in a vendor base
  # frame whose x is the base rotation axis: R_A,vendor = Ry(-pi/2) [ours].
  # Inertia: [RA7] CAD convention (positive products P_xy = +int xy dm); converted here to the tensor
  # convention I_xy = -P_xy by the loader (cad_products: true).
  cad_products: true
  bodies:
    - name: base               # [RA7] link 0
      mass: 0.234
      com: [-0.052425, -0.007120, -0.000037]
      inertia: [45.012e-6, 393.932e-6, 397.995e-6, 2.832e-6, -4.115e-6, -0.010e-6]   # xx yy zz xy xz yz, kg m^2 (from kg mm^2)
      volume: 0.157e-3         # m^3 (0.157 L)
      cob: [-0.053, -0.003, -0.001]
      drag_cd: [0.0, 0.0, 0.0]       # fixed to vehicle: its drag is part of the vehicle's [ours]
      drag_area: [0.0, 0.0, 0.0]
    - name: shoulder           # [RA7] link 1
      mass: 0.161
      com: [0.007746, 0.000112, 0.025038]
      inertia: [109.469e-6, 122.362e-6, 43.987e-6, 0.808e-6, 29.828e-6, 0.544e-6]
      volume: 0.032e-3
      cob: [0.002, -0.004, 0.031]
      drag_cd: [0.26, 0.26, 0.3]     # [Kol22] shoulder
      drag_area: [0.0020, 0.0020, 0.0013]  # [ours] m^2, cylinder d=40 mm, l=50 mm: d*l side, pi d^2/4 axial
    - name: upper_arm          # [RA7] link 2
      mass: 0.380
      com: [0.073563, -0.000091, -0.000734]
      inertia: [82.697e-6, 847.148e-6, 868.483e-6, -74.836e-6, -1.866e-6, 0.317e-6]
      volume: 0.218e-3
      cob: [0.076, 0.0, -0.001]
      drag_cd: [0.3, 1.6, 1.6]       # [Kol22] upper arm
      drag_area: [0.0013, 0.0060, 0.0060]  # [ours] cylinder d=40 mm, l=150 mm, axis x
    - name: elbow              # [RA7] link 3
      mass: 0.142
      com: [0.011188, -0.016660, 0.000148]
      inertia: [63.596e-6, 40.651e-6, 75.158e-6, -21.363e-6, -0.802e-6, 0.337e-6]
      volume: 0.032e-3
      cob: [0.002, -0.004, 0.029]
      drag_cd: [0.26, 0.3, 0.26]     # [Kol22] elbow
      drag_area: [0.0020, 0.0013, 0.0020]  # [ours] cylinder d=40 mm, l=50 mm, axis y
    - name: wrist_jaw          # [RA7] link 4 (with jaws)
      mass: 0.355
      com: [-0.000030, -0.001482, -0.100881]
      inertia: [615.921e-6, 625.307e-6, 62.574e-6, 0.067e-6, -7.916e-6, -0.428e-6]
      volume: 0.134e-3
      cob: [0.0, 0.0, -0.097]
      drag_cd: [1.8, 1.8, 0.3]       # [Kol22] wrist
      drag_area: [0.0080, 0.0080, 0.0013]  # [ours] cylinder d=40 mm, l=200 mm, axis z
  # Link added mass approximation [ours, see README]: isotropic added mass ca * rho * volume added to
  # each moving body at its COB (rigid-body-like, so the Coriolis term stays passive); rotational
  # added mass of the links neglected. ca = 0.5 averages transverse (~1, cylinder) and axial (~0).
  link_added_mass_coeff: 0.5
  # Reflected actuator (rotor x gear^2) inertia per joint, kg m^2, added to diag(M). Not published in
  # [RA7]; [ours] default 0 (pure link inertia). NOTE: the wrist-rotate DOF then has only ~7e-5 kg m^2,
  # so joint gains must scale with M (computed torque) for a 1 kHz explicit step to stay stable.
  joint_armature: [0.0, 0.0, 0.0, 0.0]
  joint_lower: [0.0, 0.0, 0.0, 0.0]       # rad [RA7 / vendor SDK ranges], informational (not enforced by the plant)
  joint_upper: [6.3, 3.8, 3.5, 6.2]       # rad
  effort_limit: [9.0, 9.0, 9.0, 9.0]       # N m [vendor URDF]
  velocity_limit: [0.5, 0.5, 0.5, 0.5]     # rad/s [vendor URDF]

tool:
  # Tool tip {E} [ours]: rigid probe / closed standard jaws. Tip lies tool_length beyond the wrist point
  # (DH frame 3/4 origin) along the jaw axis. {E}: x_E = approach direction (out of the jaws), so that
  # R_IE = I means "tool pointing along x_I, into the paper's wall".
  tool_length: 0.12            # [ours] m
  sensor_offset: 0.12          # [ours] m, F/T sensor frame {S} at the wrist, this far behind the tip along x_E
  # [ours] mid-range posture: q1 = q2 keeps the jaw axis parallel to x_B, q3 = pi/2 rolls {E} so that
  # R_BE = I exactly (tool x forward, y right, z down); tip at (0.493, -0.110, -0.139) m in {B}.
  nominal_q_m: [0.0, 0.5, 0.5, 1.5707963267948966]   # rad, posture used by initial.py
