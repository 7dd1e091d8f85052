name: study_short_range
description: >
  What the verdicts of Figs. 6-9 hang on: the short-range ke sweep of paper_short_range.yaml
  (ke = 5 ... 30, k = 10, zeta = 0) run once per value of a parameter the paper does not
  state, one at a time around our defaults: the rest-length scale l0Scale (rest lengths as a
  multiple of the muscle lengths at the start posture) and the settling band (a fraction of
  the displacement). `reacharm reproduce` tests the paper's claims on every sample.
controller:
  k: 10
  ke: [5, 10, 15, 20, 25, 30]
  zeta: 0
targets:
  points: {short: [-0.20, 0.40]}
simulation: {t_end: 6.0, dt: 0.001, tolerance: 1.0e-6}
outputs: {lyapunov: false}
compare:
  - claim: "Fig. 8: the shortest x settling time is at ke = 30"
    metric: settling_time_x
    less: {ke: 30}
    than: {ke: [5, 10, 15, 20, 25]}
  - claim: "Fig. 9: the shortest y settling time is at ke = 20"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
study:
  design: oat
  parameters:
    l0Scale: {min: 0.5, max: 2.0, scale: log, n: 7}
    settling_fraction: {min: 0.01, max: 0.05, n: 5}
  analyse: [settling_time_x, settling_time_y, max_path_deviation_m]
