# What each part of the robust controller buys on its own (issue 22's closing note; derivation notes
# D29-D31): the certified campaign's samples law on a fresh seed, the default controller against each
# ablation switch of `dynamic.robust` turned off alone, the previous round's prioritized rows, the paper's
# rows and no filter. Every label runs the same samples (paired).
#   campaign run campaigns/ablation.yaml --out bags/campaigns/ablation     # all cores; resumes
#   campaign report bags/campaigns/ablation                                # summary.json, evidence.md
# Results: docs/campaigns/ablation.
base: ../ros2_ws/src/uvms_scenario/scenarios/paper.yaml
# 60 samples (about 30 % inside the envelope, as in certified.yaml): enough to see what a part buys,
# not a certificate of its own (that is certified.yaml's).
runs: 60
# Seed 2412 is this campaign's own: nothing was tuned on it (certified.yaml uses 2207, the others 1 and 2).
seed: 2412
set:
  controller: robust       # the default profile, stated
  duration: 60.0           # the paper's 60 s
  # The design envelope (derivation note D30), declared once: the current box the controller is designed
  # for (about 55-85 % of the physical limit along an axis, 0.52 m/s per axis on the diagonal), the model
  # error and the F/T noise the force estimate is designed for (10 % of f_d = 1 N, the top of the drawn
  # noise); samples beyond the box run (allow_outside) and are recorded outside.
  design.current_max: [0.45, 0.45, 0.45]
  design.ft_noise_std: 0.1
  design.model_error: 0.2
  design.allow_outside: true
  contact.allow_k_outside_range: true   # k/k_hat 0.75 .. 1.6 leaves k_range [240, 360]
  # f0 0.6 N: the initial force certifiable over all of k_range with the 0.1 N design noise (the validator,
  # D29, rejects paper.yaml's 0.45 N at k = 360: the estimate's first interval would reach f_d - Mlo_f)
  force.f0: 0.6
vary:
  # v_c(t) = A sin(omega t + phase) u: u uniform on the sphere, one phase, A = fraction x the physical
  # limit along u at omega (bias and gusts zero)
  current:
    along_limit:
      fraction: {uniform: [0.0, 1.2]}
      omega: {uniform: [0.1, 0.6]}                    # rad/s
      phase: {uniform: [0.0, 6.283185307179586]}      # rad
      direction: sphere
  contact.k: {loguniform: [0.75, 1.6], times: 270.0}  # draw = k / k_hat: k 202 .. 432 N/m^2
  sensor.noise_rel: {uniform: [0.0, 0.1]}             # F/T noise std, fraction of f_d
pair:
  robust: {}                                          # the default controller, the scenario as it is
  no_force_estimate: {dynamic.robust.force_estimate: false}            # D29 off: raw force, untightened
  no_tracking_energy: {dynamic.robust.tracking_energy: false}          # D31 off: energy row on zeta
  no_measured_disturbance: {dynamic.robust.measured_disturbance: false}  # D30 off: the whole initial set
  # The previous round's rows (D27: per-group energy rows) and the paper's (D1-D24), with delta_bar derived
  # from the same design envelope (delta_bar null); their loader rejects a sample whose own current needs
  # more than that delta_bar (D8), so they run on part of the samples only (rejected: the rest).
  prioritized: {dynamic.row_set: prioritized, dynamic.delta_bar: null}
  paper: {controller: paper, dynamic.delta_bar: null}
  nofilter: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}
