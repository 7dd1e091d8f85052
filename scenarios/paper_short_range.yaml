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
stability: {t_end: 20.0}   # `reacharm stability` runs on to rest, until one mode is left in the decay
# Two kinds of entries. A `claim` tests a statement of the paper with a limit read from the
# paper's words (the reading rules of `reacharm reproduce`: "straight" is a deviation below
# 10 % of the reach, "smooth" one speed peak, "about X s" within 25 %); a claim that does not
# hold flags the run, it does not fail it. A `regression` holds a value of our own results
# (measured with the defaults of docs/model.md) so that a change that moves it fails.
checks:
  - regression: "energy never increases; every run converges; forces bounded"
    energy_monotone: true
    convergence: {tol: 0.002, after: 5.5}
    max_force: 46
  - where: {ke: 5}
    claim: "Fig. 4: with ke = 5 the end point moves along a very winding path"
    path_deviation: {max: {min: 0.028}}    # not straight: above 10 % of the 0.283 m reach
  - where: {ke: 25}
    claim: "Fig. 5: with ke = 25 the end point converges smoothly, close to a straight line"
    path_deviation: 0.028                  # below 10 % of the reach
    speed_peaks: 1
  - where: {ke: 5}
    claim: "Fig. 7: the velocity profiles are made smooth by increasing ke (so ke = 5 is not smooth)"
    speed_peaks: {min: 2}
  - where: {ke: 30}
    claim: "Fig. 8: the shortest x settling time is about 1.5 s, at ke = 30"
    settling_time: {x: 1.875}              # about 1.5 s: within 25 %
  - where: {ke: 20}
    claim: "Fig. 9: the shortest y settling time is about 2.0 s, at ke = 20"
    settling_time: {y: 2.5}
  - where: {ke: 5}
    regression: "Fig. 4 (ours): ke = 5 bends far to the left of the line"
    path_deviation: {left: {min: 0.07}}
  - where: {ke: 25}
    regression: "Fig. 5 (ours): ke = 25 stays close to the line, one speed peak"
    path_deviation: 0.023
    speed_peaks: 1
  - where: {ke: [5, 10]}
    regression: "Fig. 6 (ours): a small ke bends the path to the left of the line (the shoulder's side)"
    path_deviation: {left: {min: 0.035}, right: 0.042}
  - where: {ke: [20, 25, 30]}
    regression: "Fig. 6 (ours): from ke = 20 on the path bends to the other side of the line"
    path_deviation: {left: 0.002, right: {min: 0.012}}
  - regression: "Fig. 7 (ours): every speed profile is a single bell"
    speed_peaks: 1
  - where: {ke: 15}
    regression: "Fig. 8 (ours): the fastest x"
    settling_time: {x: 2.0}
  - where: {ke: 20}
    regression: "Fig. 9 (ours): the fastest y"
    settling_time: {y: 1.15}
  - where: {ke: 30}
    regression: "Fig. 8 (ours): x at ke = 30"
    settling_time: {x: 3.3}
  - where: {ke: [25, 30]}
    regression: "no overshoot at large ke"
    overshoot: 0.001
compare:
  - claim: "Fig. 6: the trajectories are made close to a straight line by increasing ke (ke = 30 straightest)"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: [5, 10, 15, 20, 25]}
  - claim: "Fig. 8: the shortest x settling time is at ke = 30"
    metric: settling_time_x
    less: {ke: 30}
    than: {ke: [5, 10, 15, 20, 25]}
  - claim: "Fig. 9: the shortest y settling time is at ke = 20"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
  - description: "Fig. 6 (ours, regression): ke = 15 has the straightest path"
    metric: max_path_deviation_m
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 6 (ours, regression): ke = 20 deviates less than a quarter of ke = 5"
    metric: max_path_deviation_m
    less: {ke: 20}
    than: {ke: 5}
    factor: 0.25
  - description: "Fig. 6 (ours, regression): ke = 30 still far straighter than ke = 5"
    metric: max_path_deviation_m
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.35
  - description: "Fig. 7 (ours, regression): speed profiles flatten as ke grows"
    metric: peak_speed_mps
    less: {ke: 30}
    than: {ke: 5}
    factor: 0.4
  - description: "Fig. 8 (ours, regression): the fastest x settles at ke = 15"
    metric: settling_time_x
    less: {ke: 15}
    than: {ke: [5, 10, 20, 25, 30]}
  - description: "Fig. 9 (ours, regression): the fastest y settles at ke = 20"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
