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
stability: {t_end: 20.0}   # `reacharm stability` runs on to rest, until one mode is left in the decay
# A `claim` tests a statement of the paper with a limit read from its words (it flags, never
# fails); a `regression` holds a value of our own results (see paper_short_range.yaml).
checks:
  - regression: "energy never increases; forces bounded"
    energy_monotone: true
    max_force: 52
  - where: {ke: [10, 15, 20, 25]}
    regression: "convergence within 2 mm by 6 s"
    convergence: {tol: 0.002, after: 6.0}
  - where: {ke: [5, 30]}
    regression: "convergence within 5 mm by 7.9 s"
    convergence: {tol: 0.005, after: 7.9}
  - where: {ke: 5}
    claim: "Fig. 10: with ke = 5 the trajectory is not smooth and winding"
    path_deviation: {max: {min: 0.057}}    # not straight: above 10 % of the 0.566 m reach
    speed_peaks: {min: 2}
  - where: {ke: 25}
    claim: "Fig. 11: with ke = 25 the end point converges smoothly along a quasi-straight line"
    path_deviation: 0.057
    speed_peaks: 1
  - where: {ke: [5, 10]}
    claim: "Fig. 13: with ke = 5 and 10 the velocity is oscillatory and settles after more than 3.0 s"
    speed_peaks: {min: 2}
    speed_settling_time: {min: 3.0}
  - where: {ke: [25, 30]}
    claim: "Fig. 13: with ke = 25 and 30 the velocity is smooth and settles in about 1.5 s"
    speed_peaks: 1
    speed_settling_time: {min: 1.125, max: 1.875}
  - where: {ke: 15}
    claim: "Fig. 14: the fastest x convergence is about 2.0 s, at ke = 15"
    settling_time: {x: 2.5}
  - where: {ke: 25}
    claim: "Fig. 15: the fastest y convergence is about 2.0 s, at ke = 25"
    settling_time: {y: 2.5}
  - where: {ke: 25}
    claim: "Fig. 17: with ke = 25 the long axis turns on the shoulder and the short axis on the target"
    ellipsoid: {major_to_shoulder_deg: 30, minor_to_target_deg: 30}
  - where: {ke: 25}
    claim: "Fig. 17: the ellipsoid becomes gradually small as the end-point velocity increases"
    ellipsoid: {growth_to_peak_speed: {max: 1.0}}
  - where: {ke: 5}
    claim: "Fig. 18: with ke = 5 the long and short axes are nearly equal"
    ellipsoid: {axis_ratio: 1.5}
  - where: {ke: 5}
    regression: "Fig. 10 (ours): ke = 5 winds far left and folds the wrist back"
    path_deviation: {left: {min: 0.15}}
    final_wrist_angle: {max: -120}
    speed_peaks: {min: 4}
  - where: {ke: 25}
    regression: "Fig. 11 (ours): ke = 25 stays near the line, one speed peak"
    path_deviation: 0.035
    speed_peaks: 1
  - where: {ke: [5, 10]}
    regression: "Fig. 13 (ours): ke = 5 and 10 oscillate and settle just under 3 s"
    speed_peaks: {min: 4}
    speed_settling_time: {min: 2.7, max: 3.1}
  - where: {ke: [25, 30]}
    regression: "Fig. 13 (ours): ke = 25 and 30 are single bells"
    speed_peaks: 1
    speed_settling_time: 2.5
  - where: {ke: 15}
    regression: "Fig. 14 (ours): the fastest x"
    settling_time: {x: 1.25}
  - where: {ke: 20}
    regression: "Fig. 15 (ours): the fastest y"
    settling_time: {y: 1.4}
  - where: {ke: 25}
    regression: "Figs. 14-15 (ours): ke = 25"
    settling_time: {x: 4.0, y: 1.6}
  - where: {ke: [20, 25, 30]}
    regression: "no overshoot at large ke"
    overshoot: 0.001
  - where: {ke: 25}
    regression: "Fig. 17 (ours): axes near the shoulder and target lines; the ellipsoid grows"
    ellipsoid: {major_to_shoulder_deg: 30, minor_to_target_deg: 40, growth_to_peak_speed: {min: 3.0}}
  - where: {ke: 5}
    regression: "Fig. 18 (ours): ke = 5 is elongated"
    ellipsoid: {axis_ratio: {min: 3.0}}
compare:
  - claim: "Fig. 12: the trajectories become close to straight lines as ke increases (10 vs 5)"
    metric: max_path_deviation_m
    less: {ke: 10}
    than: {ke: 5}
  - claim: "Fig. 12: ... (15 vs 10)"
    metric: max_path_deviation_m
    less: {ke: 15}
    than: {ke: 10}
  - claim: "Fig. 12: ... (20 vs 15)"
    metric: max_path_deviation_m
    less: {ke: 20}
    than: {ke: 15}
  - claim: "Fig. 12: ... (25 vs 20)"
    metric: max_path_deviation_m
    less: {ke: 25}
    than: {ke: 20}
  - claim: "Fig. 12: ... (30 vs 25)"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 25}
  - claim: "Fig. 14: the fastest x convergence is at ke = 15"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - claim: "Fig. 15: the fastest y convergence is at ke = 25"
    metric: settling_time_y
    less: {ke: 25}
    than: {ke: [5, 10, 15, 20, 30]}
  - claim: "Fig. 18: with ke = 5 the damping ellipsoid is relatively small (against ke = 25)"
    metric: ellipsoid_major_at_peak_speed_Ns_per_m
    less: {ke: 5}
    than: {ke: 25}
    factor: 0.5
  - description: "Fig. 12 (ours, regression): each ke deviates at least 10 % less than the one before"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 25}
    factor: 0.9
  - description: "Fig. 13 (ours, regression): speed profiles flatten as ke grows"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.5
  - description: "Fig. 13 (ours, regression): the speed of ke = 25 settles far sooner than that of ke = 5 and 10"
    metric: speed_settling_time_s
    less: {ke: 25}
    than: {ke: [5, 10]}
    factor: 0.7
  - description: "Fig. 14 (ours, regression): the fastest x settles at ke = 15"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 15 (ours, regression): the fastest y settles at ke = 20"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
  - description: "Fig. 18 (ours, regression): ke = 5 far smaller than ke = 25 at peak speed"
    metric: ellipsoid_major_at_peak_speed_Ns_per_m
    less: {ke: 5}
    than: {ke: 25}
    factor: 0.3
  - description: "Figs. 17-18 (ours, regression): the long axis nearer the shoulder line with ke = 25 than with ke = 5"
    metric: ellipsoid_major_to_shoulder_deg
    less: {ke: 25}
    than: {ke: 5}
    factor: 0.7
