name: paper_virtual_damper
description: >
  Section 6, Table 4, Figs. 20-23: the virtual spring-damper of Eq. (43). Table 4's pair on
  the middle range, (ke = 5, zeta = 1) against (ke = 25, zeta = 0), and the ke = 5 ... 30
  sweeps of Section 4 on both ranges with the damper (zeta = 1).
controller:
  - {k: 10, ke: [5, 10, 15, 20, 25, 30], zeta: 1}
  - {k: 10, ke: 25, zeta: 0, targets: middle}
targets:
  points: {short: [-0.20, 0.40], middle: [-0.40, 0.20]}
outputs: {ellipsoids: true}             # damping ellipsoids along every run (Figs. 16-18)
plots: {runs: {target: middle, ke: [5, 25]}, ellipsoids: {target: middle, ke: [5, 25]}}   # Figs. 20-23
simulation: {t_end: 8.0, dt: 0.001, tolerance: 1.0e-6}
stability: {t_end: 20.0}   # `reacharm stability` runs on to rest, until one mode is left in the decay
# What our defaults reproduce of Section 6 (measured values in the comments; see README.md).
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - regression: "energy never increases; forces bounded"
    energy_monotone: true
    max_force: 50
  - where: {zeta: 1, ke: [5, 10]}
    regression: "with the damper, within 2 mm by 3.5 s"
    convergence: {tol: 0.002, after: 3.5}
  - where: {target: middle, ke: 5, zeta: 1}
    claim: "Fig. 20: with the damper (ke = 5, zeta = 1) the end point converges to the desired point smoothly"
    speed_peaks: 1
    convergence: {tol: 0.002, after: 7.9}  # "converges": within 2 mm at t_end
  - where: {target: middle, ke: 25, zeta: 0}
    claim: "Fig. 21: without it (ke = 25, zeta = 0) the end point converges to the desired point smoothly"
    speed_peaks: 1
    convergence: {tol: 0.002, after: 7.9}
  - where: {target: middle, ke: 25, zeta: 0}
    regression: "Fig. 21 (ours): within 2 mm by 6 s"
    convergence: {tol: 0.002, after: 6.0}
  - where: {zeta: 1, target: short}
    regression: "the damper's overshoot on the short range at ke = 5"
    overshoot: 0.006
  - where: {zeta: 1, ke: [10, 15, 20, 25, 30]}
    regression: "no overshoot with the damper at ke >= 10"
    overshoot: 0.001
  - where: {zeta: 1, ke: 10, target: short}
    regression: "settling with the damper, short range, ke = 10"
    settling_time: {x: 1.45}
  - where: {zeta: 1, ke: 10, target: middle}
    regression: "settling with the damper, middle range, ke = 10"
    settling_time: {x: 2.3, y: 1.55}
compare:
  - claim: "Figs. 22-23: the output forces with the damper are obviously reduced (by more than a quarter)"
    metric: max_force_N
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.75
  - claim: "Figs. 20-21: the final orientation of the wrist is more natural with the damper (less bent)"
    metric: final_wrist_angle_abs_deg
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
  - description: "Figs. 22-23 (ours, regression): the damper with ke = 5 needs far lower muscle forces"
    metric: max_force_N
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.6
  - description: "Figs. 20-21 (ours, regression): the wrist ends less bent with the damper"
    metric: final_wrist_angle_abs_deg
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.7
  - description: "Table 4 (ours, regression): the damper with ke = 5 settles x sooner"
    metric: settling_time_x
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.75
