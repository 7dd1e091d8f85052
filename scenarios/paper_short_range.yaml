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
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - energy_monotone: true
    convergence: {tol: 0.002, after: 5.5}   # slowest: ke = 5, within 2 mm from 5.45 s on
    max_force: 46                          # ke = 30: 42.2 N
  - where: {ke: 5}
    claim: "Fig. 4: with ke = 5 the end point moves along a very winding path, yet converges"
    path_deviation: {left: {min: 0.07}}    # 82.9 mm left of the straight line (ke = 25: 20.2 mm)
  - where: {ke: 25}
    claim: "Fig. 5: with ke = 25 the end point converges smoothly, close to a straight line"
    path_deviation: 0.023                  # 20.2 mm (of a 0.28 m reach), all right of the line
    speed_peaks: 1
  - where: {ke: [5, 10]}
    claim: "Fig. 6: a small ke bends the path to the left of the line (the shoulder's side)"
    path_deviation: {left: {min: 0.035}, right: 0.042}   # left 82.9, 38.3 mm; right 38.6, 16.1 mm
  - where: {ke: [20, 25, 30]}
    claim: "Fig. 6: from ke = 20 on the path bends to the other side of the line"
    path_deviation: {left: 0.002, right: {min: 0.012}}   # left <= 1.0 mm; right 14.1, 20.2, 24.4 mm
  - claim: "Fig. 7: every speed profile is a single bell (none to smooth out)"
    speed_peaks: 1
  - where: {ke: 15}
    settling_time: {x: 2.0}                # 1.83 s, the fastest x of the sweep
  - where: {ke: 20}
    settling_time: {y: 1.15}               # 1.02 s, the fastest y (paper: ~2.0 s at ke = 20)
  - where: {ke: 30}
    claim: "Fig. 8: the shortest x settling time is about 1.5 s at ke = 30 (ours: 2.97 s)"
    settling_time: {x: 3.3}                # 2.97 s: not reproduced
  - where: {ke: [25, 30]}
    overshoot: 0.001                       # 0.4 mm, 0.0 mm
compare:
  - description: "Fig. 6: ke = 15 has the straightest path (11.1 mm from the line; ke = 5: 82.9 mm)"
    metric: max_path_deviation_m
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 6: paths straighten as ke grows (ke = 20: 14.1 mm vs ke = 5: 82.9 mm)"
    metric: max_path_deviation_m
    less: {ke: 20}
    than: {ke: 5}
    factor: 0.25
  - description: "Fig. 6: ke = 30 (24.4 mm) still far straighter than ke = 5"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.35
  - description: "Fig. 7: speed profiles flatten as ke grows (0.46 vs 1.42 m/s)"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.4
  - description: "Fig. 8: the fastest x settles at ke = 15 (1.83 s; paper: ke = 30, about 1.5 s)"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 9: the fastest y settles at ke = 20 (1.02 s; paper: ke = 20, about 2.0 s)"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
