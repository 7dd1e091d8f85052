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
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - energy_monotone: true
    max_force: 52                          # ke = 30: 47.3 N
  - where: {ke: [10, 15, 20, 25]}
    convergence: {tol: 0.002, after: 6.0}  # slowest: ke = 25, within 2 mm from 5.80 s on
  - where: {ke: [5, 30]}
    convergence: {tol: 0.005, after: 7.9}  # ke = 5: within 5 mm from 7.86 s on
  - where: {ke: 5}
    claim: "Fig. 10: ke = 5 takes a winding route and ends in a posture impossible for a human"
    path_deviation: {left: {min: 0.15}}    # 187.4 mm from the line
    final_wrist_angle: {max: -120}         # -152.8 deg: the hand folded back past any wrist's range
    speed_peaks: {min: 4}                  # 5
  - where: {ke: 25}
    claim: "Fig. 11: ke = 25 converges smoothly along a quasi-straight line over a 0.57 m reach"
    path_deviation: 0.035                  # 30.6 mm
    speed_peaks: 1
  - where: {ke: [5, 10]}
    claim: "Fig. 13: ke = 5 and 10 are oscillatory and settle after more than 3.0 s"
    speed_peaks: {min: 4}                  # 5, 4 peaks of |v|
    speed_settling_time: {min: 2.7, max: 3.1}   # 2.95, 2.82 s: just under the paper's 3 s
  - where: {ke: [25, 30]}
    claim: "Fig. 13: ke = 25 and 30 are smooth and settle in about 1.5 s"
    speed_peaks: 1
    speed_settling_time: 2.5               # 1.78, 2.36 s
  - where: {ke: 15}
    settling_time: {x: 1.25}               # 1.11 s, the fastest x (paper: ~2.0 s at ke = 15)
  - where: {ke: 20}
    settling_time: {y: 1.4}                # 1.26 s, the fastest y (paper: ~2.0 s at ke = 25)
  - where: {ke: 25}
    settling_time: {x: 4.0, y: 1.6}        # 3.69 s, 1.44 s (paper: ~1.5 s: y only)
  - where: {ke: [20, 25, 30]}
    overshoot: 0.001                       # 0.0 mm
  - where: {ke: 25}
    claim: "Fig. 17: with ke = 25 the long axis turns on the shoulder, the short axis on the target"
    ellipsoid: {major_to_shoulder_deg: 30, minor_to_target_deg: 40}   # medians while moving: 26.6, 36.2 deg
  - where: {ke: 25}
    claim: "Fig. 17: the ellipsoid is large at the start and small at high speed (ours grows 3.5x)"
    ellipsoid: {growth_to_peak_speed: {min: 3.0}}   # major semi-axis 2.57 -> 9.09 N s/m: not reproduced
  - where: {ke: 5}
    claim: "Fig. 18: with ke = 5 the long and short axes are nearly equal (ours: ratio 3.3)"
    ellipsoid: {axis_ratio: {min: 3.0}}    # median 3.28 while moving (ke = 25: 2.23): not reproduced
compare:
  - description: "Fig. 12: paths straighten as ke grows: ke = 10 (146 mm) < ke = 5 (187 mm)"
    metric: max_path_deviation_m
    less: {ke: 10}
    than: {ke: 5}
    factor: 0.9
  - description: "Fig. 12: ke = 15 (116 mm) < ke = 10"
    metric: max_path_deviation_m
    less: {ke: 15}
    than: {ke: 10}
    factor: 0.9
  - description: "Fig. 12: ke = 20 (70 mm) < ke = 15"
    metric: max_path_deviation_m
    less: {ke: 20}
    than: {ke: 15}
    factor: 0.9
  - description: "Fig. 12: ke = 25 (31 mm) < ke = 20"
    metric: max_path_deviation_m
    less: {ke: 25}
    than: {ke: 20}
    factor: 0.9
  - description: "Fig. 12: ke = 30 (19 mm) < ke = 25"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 25}
    factor: 0.9
  - description: "Fig. 13: speed profiles flatten as ke grows (0.95 vs 2.19 m/s)"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.5
  - description: "Fig. 13: the speed of ke = 25 settles far sooner than that of ke = 5 and 10 (1.78 vs 2.95, 2.82 s)"
    metric: speed_settling_time_s
    less: {ke: 25}
    than: {ke: [5, 10]}
    factor: 0.7
  - description: "Fig. 14: the fastest x settles at ke = 15 (1.11 s; paper: ke = 15, about 2.0 s)"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 15: the fastest y settles at ke = 20 (1.26 s; paper: ke = 25, about 2.0 s)"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
  - description: "Fig. 18: with ke = 5 the ellipsoid is far smaller than with ke = 25 (1.36 vs 9.09 N s/m at peak speed)"
    metric: ellipsoid_major_at_peak_speed_Ns_per_m
    less: {ke: 5}
    than: {ke: 25}
    factor: 0.3
  - description: "Figs. 17-18: the long axis turns on the shoulder with ke = 25 (26.6 deg), not with ke = 5 (47.2 deg)"
    metric: ellipsoid_major_to_shoulder_deg
    less: {ke: 25}
    than: {ke: 5}
    factor: 0.7
