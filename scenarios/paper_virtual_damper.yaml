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
checks:
  - energy_monotone: true
    max_force: 50                          # ke = 30: 46.8 N
  - where: {zeta: 1, ke: [5, 10]}
    convergence: {tol: 0.002, after: 3.5}  # slowest: middle, within 2 mm from 3.07 s on
  - where: {zeta: 1, target: short}
    overshoot: 0.006                       # ke = 5: 5.1 mm (44 mm without the damper)
  - where: {zeta: 1, ke: [10, 15, 20, 25, 30]}
    overshoot: 0.001                       # <= 0.1 mm
  - where: {zeta: 1, ke: 10, target: short}
    settling_time: {x: 1.45}               # 1.29 s
  - where: {zeta: 1, ke: 10, target: middle}
    settling_time: {x: 2.3, y: 1.55}       # 2.10 s, 1.39 s
compare:
  - description: "Table 4, Figs. 22-23: the damper with ke = 5 needs far lower muscle forces (23.5 vs 42.6 N)"
    metric: max_force_N
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.6
  - description: "Table 4: the damper with ke = 5 settles x sooner (2.49 vs 3.69 s)"
    metric: settling_time_x
    less: {ke: 5, zeta: 1}
    than: {ke: 25, zeta: 0}
    factor: 0.75
