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
# What our defaults reproduce of Section 6 (measured values in the comments; see README.md).
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - energy_monotone: true
    max_force: 50                          # ke = 30: 46.8 N
  - where: {zeta: 1, ke: [5, 10]}
    convergence: {tol: 0.002, after: 3.5}  # slowest: middle, within 2 mm from 3.07 s on
  - where: {target: middle, ke: 5, zeta: 1}
    claim: "Figs. 20-21: with the damper (ke = 5) and without it (ke = 25) the end point converges smoothly"
    speed_peaks: 1                         # and within 2 mm from 3.07 s on (above)
  - where: {target: middle, ke: 25, zeta: 0}
    claim: "Figs. 20-21: with the damper (ke = 5) and without it (ke = 25) the end point converges smoothly"
    convergence: {tol: 0.002, after: 6.0}  # within 2 mm from 5.80 s on
    speed_peaks: 1
  - where: {zeta: 1, target: short}
    overshoot: 0.006                       # ke = 5: 5.1 mm (44 mm without the damper)
  - where: {zeta: 1, ke: [10, 15, 20, 25, 30]}
    overshoot: 0.001                       # <= 0.1 mm
  - where: {zeta: 1, ke: 10, target: short}
    settling_time: {x: 1.45}               # 1.29 s
  - where: {zeta: 1, ke: 10, target: middle}
    settling_time: {x: 2.3, y: 1.55}       # 2.11 s, 1.40 s
compare:
  - description: "Figs. 22-23: the damper with ke = 5 needs far lower muscle forces (23.5 vs 42.6 N)"
    metric: max_force_N
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.6
  - description: "Figs. 20-21: the wrist's final orientation is more natural with the damper: less bent (26.5 vs 44.7 deg)"
    metric: final_wrist_angle_abs_deg
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.7
  - description: "Table 4: the damper with ke = 5 settles x sooner (2.49 vs 3.69 s)"
    metric: settling_time_x
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.75
