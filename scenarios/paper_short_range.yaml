name: paper_short_range
description: >
  Section 4, Figs. 4-9: short-range reach from (0.0, 0.60) to (-0.20, 0.40) m with the
  virtual spring k = 10 and internal forces ke = 5 ... 30 (zeta = 0, Eq. 14).
controller:
  k: 10
  ke: [5, 10, 15, 20, 25, 30]
  zeta: 0
targets:
  points: {short: [-0.20, 0.40]}
outputs: {ellipsoids: true}             # damping ellipsoids along every run (Figs. 16-18)
plots: {runs: {ke: [5, 25]}, ellipsoids: {ke: [10, 25]}}   # Figs. 4, 5; Figs. 17, 18 on this range
simulation: {t_end: 6.0, dt: 0.001, tolerance: 1.0e-6}
# What our defaults reproduce of Section 4 (measured values in the comments; see README.md).
checks:
  - energy_monotone: true
    convergence: {tol: 0.002, after: 5.5}   # slowest: ke = 5, within 2 mm from 5.45 s on
    max_force: 46                          # ke = 30: 42.2 N
  - where: {ke: 15}
    settling_time: {x: 2.0}                # 1.83 s, the fastest x of the sweep
  - where: {ke: 20}
    settling_time: {y: 1.15}               # 1.02 s, the fastest y (paper: ~2.0 s at ke = 20)
  - where: {ke: 30}
    settling_time: {x: 3.3}                # 2.97 s (paper: ~1.5 s, the fastest: not reproduced)
  - where: {ke: [25, 30]}
    overshoot: 0.001                       # 0.4 mm, 0.0 mm
compare:
  - description: "Fig. 6: paths straighten as ke grows (ke = 20: 16 mm vs ke = 5: 83 mm)"
    metric: max_path_deviation_m
    less: {ke: 20}
    than: {ke: 5}
    factor: 0.25
  - description: "Fig. 6: ke = 30 (24 mm) still far straighter than ke = 5"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.35
  - description: "Fig. 7: speed profiles flatten as ke grows (0.46 vs 1.42 m/s)"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.4
