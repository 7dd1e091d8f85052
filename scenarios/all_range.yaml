name: all_range
description: >
  Section 6, Figs. 24-27: reaches to 8 targets A ... H on a ring of radius 0.1 m around the
  start (0.0, 0.60) m, A at 180 deg and counter-clockwise, so that F, G, H lie in the
  extension direction (away from the shoulder); with the virtual spring-damper
  (ke = 5, zeta = 1) and with the spring only (ke = 25, zeta = 0), as in Table 4. The paper
  does not give its targets: the ring and its radius are our choice (G = (0, 0.70) m is
  near the edge of the 0.73 m reach).
controller:
  - {k: 10, ke: 5, zeta: 1}
  - {k: 10, ke: 25, zeta: 0}
targets:
  ring: {n: 8, radius: 0.10, center: start, start_angle_deg: 180,
         labels: [A, B, C, D, E, F, G, H]}
simulation: {t_end: 6.0, dt: 0.001, tolerance: 1.0e-6}
stability: {t_end: 60.0}   # `reacharm stability` runs on to rest; the ring's slowest runs need 60 s
plots: {runs: false}                    # Figs. 24-27 are the paths and speeds only
# What our defaults reproduce of Section 6 (measured values in the comments; see README.md).
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - regression: "energy never increases"
    energy_monotone: true
  - where: {zeta: 1}
    regression: "Fig. 24 (ours): with the damper every target converges and settles"
    convergence: {tol: 0.002, after: 4.5}
    settling_time: {x: 3.0, y: 4.6}
    overshoot: 0.015
    max_force: 10
  - where: {zeta: 0}
    regression: "forces without the damper"
    max_force: 36
  - where: {zeta: 0, target: [F, G, H]}
    regression: "Fig. 27 (ours): without the damper F, G, H oscillate"
    speed_peaks: {min: 5}
  - where: {zeta: 0, target: [G, H]}
    regression: "Fig. 25 (ours): G and H do not overshoot but creep and are still moving at 6 s"
    overshoot: 0.001
    speed_settling_time: {min: 6.0}
  - where: {zeta: 1, target: [F, G, H]}
    regression: "Fig. 26 (ours): with the damper F, G, H have one speed peak"
    speed_peaks: 1
  - where: {zeta: 1, target: [F, G, H]}
    claim: "Fig. 26: with the damper the oscillation of F, G, H is decreased (to a single speed peak)"
    speed_peaks: 1
compare:
  - claim: "Fig. 26: in particular for F, G, H the oscillation is decreased by the damper"
    metric: speed_peaks
    less: {zeta: 1, target: [F, G, H]}
    than: {zeta: 0, target: [F, G, H]}
  - description: "Figs. 22-25 (ours, regression): the damper (ke = 5) needs about a quarter of the muscle force"
    metric: max_force_N
    less: {zeta: 1}
    than: {zeta: 0}
    factor: 0.3
  - description: "Figs. 24-25 (ours, regression): the damper reduces the overshoot at E and F"
    metric: overshoot_m
    less: {zeta: 1, target: [E, F]}
    than: {zeta: 0, target: [E, F]}
    factor: 0.5
  - description: "Figs. 24-25 (ours, regression): in the extension direction the spring alone has not converged by 6 s"
    metric: final_error_m
    less: {zeta: 1, target: [F, G, H]}
    than: {zeta: 0, target: [F, G, H]}
    factor: 0.1
  - description: "Figs. 26-27 (ours, regression): the damper removes the oscillation of F, G, H"
    metric: speed_peaks
    less: {zeta: 1, target: [F, G, H]}
    than: {zeta: 0, target: [F, G, H]}
    factor: 0.5
