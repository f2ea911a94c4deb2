# "True plant" used by the simulator: nominal file + overrides (robustness exercise, derivation note D2).
# [ours] perturbations: +5 % vehicle mass, +20 % damping, +10 % added mass, displaced volume re-trimmed
# for the heavier vehicle but 0.034 kg short (true UVMS -0.33 N net, nominal +0.21 N), CB shifted 2 mm.
base: bluerov2_heavy_alpha5.yaml
overrides:
  vehicle:
    mass: 14.175                                   # 13.5 * 1.05
    volume: 0.01484                                # [ours] -> net buoyancy -0.33 N
    r_b_B: [0.0, 0.0, -0.012]
    added_mass: [6.996, 7.832, 20.548, 0.2079, 0.1485, 0.2442]          # nominal * 1.10
    linear_damping: [16.44, 0.0, 39.6, 0.0, 0.96, 0.0]                   # nominal * 1.20
    quadratic_damping: [169.2, 260.4, 228.0, 1.428, 0.564, 1.8]          # nominal * 1.20
