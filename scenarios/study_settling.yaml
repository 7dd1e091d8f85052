name: study_settling
description: >
  Fig. 8 against the settling band: the paper states no band for its settling times. The
  short-range sweep of Section 4 (ke = 5 ... 30, k = 10, zeta = 0), its settling times read
  with bands of 1 to 5 % of the displacement. Which ke settles x fastest, and from which band
  on is it the paper's ke = 30?
controller:
  k: 10
  ke: [5, 10, 15, 20, 25, 30]
  zeta: 0
targets:
  points: {short: [-0.20, 0.40]}
simulation: {t_end: 6.0, dt: 0.001, tolerance: 1.0e-6}
compare:
  - description: "Fig. 8: the shortest x settling time is at ke = 30"
    metric: settling_time_x
    less: {ke: 30}
    than: {ke: [5, 10, 15, 20, 25]}
  - description: "Fig. 9: the shortest y settling time is at ke = 20"
    metric: settling_time_y
    less: {ke: 20}
    than: {ke: [5, 10, 15, 25, 30]}
study:
  design: grid
  parameters:
    settling_fraction: {min: 0.01, max: 0.05, n: 9}
  analyse: [settling_time_x, settling_time_y]
