# The certified controller's evidence campaign (issue 22, item 5): the default controller (`controller:
# robust`, derivation notes D28-D31, the scenario as it is) against the same profile with every CBF layer
# off, on currents along random directions up to and beyond the physical limit along each direction
# (derivation note D23), with the stiffness inside and outside k_range and 0-10 % F/T noise. The design
# envelope is declared once, below; samples beyond it run and are recorded as outside.
#   campaign plan campaigns/certified.yaml --out bags/campaigns/certified   # limits; how many are inside
#   campaign run campaigns/certified.yaml --out bags/campaigns/certified    # all cores; resumes
#   campaign twins bags/campaigns/certified                                 # every 10th sample, node graph
#   campaign report bags/campaigns/certified                                # summary.json, evidence.md
# Spec format: uvms_campaign/spec.py (the along_limit law: there); results: docs/campaigns/certified.
base: ../ros2_ws/src/uvms_scenario/scenarios/paper.yaml
# Inside the envelope: within the current box, at most 80 % of the limit along the sample's direction and
# k in k_range. About 30 % of the samples (campaign plan counts them: 157 of 520): >= 150 inside
# runs, so that the lower 95 % bound of the inside SAFE rate can reach 97 % (0.025^(1/n) >= 0.97 needs
# n >= 122).
runs: 520
# Seed 2207 is this campaign's own: no controller or scenario parameter was tuned on it or on any of its
# samples (the other specs use seeds 1 and 2).
seed: 2207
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
  nofilter: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}
twins:
  every: 10        # samples 0, 10, 20, ...: 10 % of the samples also run through the node graph
  labels: [robust]
