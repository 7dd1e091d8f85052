name: study_middle_range
description: >
  What the verdicts of Figs. 12-15, 17 and 18 hang on: the middle-range ke sweep of
  paper_middle_range.yaml (ke = 5 ... 30, k = 10, zeta = 0, with the damping ellipsoid) run
  once per value of the rest-length scale l0Scale and of the settling band, one at a time
  around our defaults. `reacharm reproduce` tests the paper's claims on every sample.
controller:
  k: 10
  ke: [5, 10, 15, 20, 25, 30]
  zeta: 0
targets:
  points: {middle: [-0.40, 0.20]}
simulation: {t_end: 8.0, dt: 0.001, tolerance: 1.0e-6}
outputs: {ellipsoids: true, lyapunov: false}
compare:
  - claim: "Fig. 14: the fastest x convergence is at ke = 15"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - claim: "Fig. 15: the fastest y convergence is at ke = 25"
    metric: settling_time_y
    less: {ke: 25}
    than: {ke: [5, 10, 15, 20, 30]}
study:
  design: oat
  parameters:
    l0Scale: {min: 0.5, max: 2.0, scale: log, n: 7}
    settling_fraction: {min: 0.01, max: 0.05, n: 5}
  analyse: [settling_time_x, settling_time_y, speed_settling_time_s]
