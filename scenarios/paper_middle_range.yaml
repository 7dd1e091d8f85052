name: paper_middle_range
description: >
  Section 4, Figs. 10-15: middle-range reach from (0.0, 0.60) to (-0.40, 0.20) m with the
  virtual spring k = 10 and internal forces ke = 5 ... 30 (zeta = 0, Eq. 14).
controller:
  k: 10
  ke: [5, 10, 15, 20, 25, 30]
  zeta: 0
targets:
  points: {middle: [-0.40, 0.20]}
outputs: {ellipsoids: true}             # damping ellipsoids along every run (Figs. 16-18)
plots: {runs: {ke: [5, 25]}, ellipsoids: {ke: [10, 25]}}   # Figs. 10, 11; Figs. 17, 18
simulation: {t_end: 8.0, dt: 0.001, tolerance: 1.0e-6}
# What our defaults reproduce of Section 4 (measured values in the comments; see README.md).
checks:
  - energy_monotone: true
    max_force: 52                          # ke = 30: 47.4 N
  - where: {ke: [10, 15, 20, 25]}
    convergence: {tol: 0.002, after: 6.0}  # slowest: ke = 25, within 2 mm from 5.80 s on
  - where: {ke: [5, 30]}
    convergence: {tol: 0.005, after: 7.9}  # ke = 5: within 5 mm from 7.86 s on
  - where: {ke: 15}
    settling_time: {x: 1.25}               # 1.11 s, the fastest x (paper: ~2.0 s at ke = 15)
  - where: {ke: 20}
    settling_time: {y: 1.4}                # 1.27 s, the fastest y (paper: ~2.0 s at ke = 25)
  - where: {ke: 25}
    settling_time: {x: 4.0, y: 1.6}        # 3.69 s, 1.42 s (paper: ~1.5 s: y only)
  - where: {ke: [20, 25, 30]}
    overshoot: 0.001                       # 0.0 mm
compare:
  - description: "Fig. 13: ke = 5 settles far later than ke = 25 (y: 5.13 s vs 1.42 s)"
    metric: settling_time_y
    less: {ke: 25}
    than: {ke: 5}
    factor: 0.35
  - description: "Fig. 13: ke = 10 settles later than ke = 25 (y: 2.64 s vs 1.42 s; paper: > 3 s)"
    metric: settling_time_y
    less: {ke: 25}
    than: {ke: 10}
    factor: 0.6
  - description: "Fig. 12: paths straighten as ke grows (ke = 30: 19 mm vs ke = 5: 189 mm)"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.15
  - description: "Fig. 13: speed profiles flatten as ke grows (0.95 vs 2.19 m/s)"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.5
