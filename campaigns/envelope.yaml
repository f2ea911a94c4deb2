# The standing safety envelope (issue "safety campaigns"): the paper scenario over currents, wall
# stiffness, model error, F/T noise and force profiles, every sample run with the CBF filter and without.
#   campaign run campaigns/envelope.yaml --out bags/campaigns/envelope      (make campaign)
#   campaign report bags/campaigns/envelope
# Keys are dotted scenario keys (ros2_ws/src/uvms_scenario/uvms_scenario/scenario.py); spec format:
# uvms_campaign/spec.py and docs/campaigns.md.
base: ../ros2_ws/src/uvms_scenario/scenarios/paper.yaml
runs: 1000
seed: 1
set:
  # the paper profile's study (its rows, delta_bar from each sample's own current): the robust profile's
  # campaign is campaigns/certified.yaml; currents beyond paper.yaml's design envelope are the point here
  controller: paper
  design.allow_outside: true
  # 30 s, not the paper's 60 s: every omega in [0.1, 0.6] rad/s reaches its first current peak by
  # t = pi / (2 omega) <= 15.7 s, and 2,000 runs then take ~80 min on 2 cores (60 s: ~2.6 h).
  duration: 30.0
  # The disturbance bound of the robust rows is derived per sample from the sample's own current (its
  # peak |bias| + |amplitude| + 3 gust std) with a 20 % model-error margin: the controller is told the
  # current bound of the run, as in the paper (|delta| <= delta_bar). The paper file's fixed bound is
  # dropped (it covers only 0.1 m/s).
  dynamic.delta_bar: null
  dynamic.disturbance.current_max: auto
  dynamic.disturbance.model_error: 0.2
  contact.allow_k_outside_range: true   # k/k_hat 0.5 .. 2 leaves the design interval k_range [240, 360]
vary:
  current.amplitude: {uniform: [0.0, 0.4], size: 3, same: true}   # m/s on x, y, z of {I}
  current.omega: {uniform: [0.1, 0.6]}                            # rad/s
  current.bias: {uniform: [-0.1, 0.1], size: 3}                   # m/s, independent per axis
  current.gusts.std: {uniform: [0.0, 0.03], size: 3, same: true}  # m/s, Gauss-Markov gusts
  contact.k: {loguniform: [0.5, 2.0], times: 270.0}               # draw = k / k_hat (k_hat = 270)
  # model error of the true plant against the controller's nominal model (nominal values x draw)
  plant.true_overrides.vehicle.quadratic_damping:
    {uniform: [0.8, 1.2], times: [141.0, 217.0, 190.0, 1.19, 0.47, 1.5]}
  plant.true_overrides.vehicle.added_mass:
    {uniform: [0.8, 1.2], times: [6.36, 7.12, 18.68, 0.189, 0.135, 0.222]}
  sensor.noise_rel: {uniform: [0.0, 0.1]}
  force.f_d:                                                      # the v2 force profiles (choice index)
    choice:
      - 1.0
      - {type: sine, mean: 1.1, amplitude: 0.15, omega: 0.3}
      - {type: ramp, start: 1.0, end: 1.25, t0: 10.0, t1: 30.0}
      - {type: steps, times: [0.0, 20.0, 40.0], values: [1.0, 1.2, 0.95], smooth: 2.0}
pair:
  cbf: {}
  off: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}
