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
plots: {runs: false}                    # Figs. 24-27 are the paths and speeds only
# What our defaults reproduce of Section 6 (measured values in the comments; see README.md).
# An entry with a `claim` holds a statement of the paper; the reproduction report
# (`reacharm reproduce`) shows each beside the paper's figure, with its verdict.
checks:
  - energy_monotone: true
  - where: {zeta: 1}
    claim: "Fig. 24, Conclusion: with the damper every target converges, with little heterogeneity"
    convergence: {tol: 0.002, after: 4.5}  # slowest: G, within 2 mm from 4.24 s on
    settling_time: {x: 3.0, y: 4.6}        # worst: 2.64 s (C), 4.24 s (G)
    overshoot: 0.015                       # worst: D, 13.6 mm (0 without the damper)
    max_force: 10                          # 9.1 N
  - where: {zeta: 0}
    max_force: 36                          # 34.4 N
  - where: {zeta: 0, target: [F, G, H]}
    claim: "Figs. 25, 27: without the damper the reaches in the extension direction (F, G, H) oscillate"
    speed_peaks: {min: 5}                  # 10, 6, 7 peaks of |v|
  - where: {zeta: 0, target: [G, H]}
    claim: "Fig. 25: excessive overshoot at F, G, H; ours overshoots at F only, G and H creep instead"
    overshoot: 0.001                       # 0.0 mm; 19.5 and 12.7 mm short of the target at 6 s
    speed_settling_time: {min: 6.0}        # still moving at 6 s (not settled within t_end)
  - where: {zeta: 1, target: [F, G, H]}
    claim: "Figs. 24, 26: with the damper the oscillation of F, G, H is gone"
    speed_peaks: 1
compare:
  - description: "Figs. 22-25: the damper (ke = 5) needs about a quarter of the muscle force"
    metric: max_force_N
    less: {zeta: 1}
    than: {zeta: 0}
    factor: 0.3
  - description: "Figs. 24-25: the damper reduces the overshoot where the spring alone overshoots (E, F)"
    metric: overshoot_m
    less: {zeta: 1, target: [E, F]}
    than: {zeta: 0, target: [E, F]}
    factor: 0.5
  - description: "Figs. 24-25: in the extension direction (F, G, H) the spring alone has not converged by 6 s"
    metric: final_error_m
    less: {zeta: 1, target: [F, G, H]}
    than: {zeta: 0, target: [F, G, H]}
    factor: 0.1
  - description: "Figs. 26-27: the damper removes the oscillation of F, G, H (1 speed peak against 6-10)"
    metric: speed_peaks
    less: {zeta: 1, target: [F, G, H]}
    than: {zeta: 0, target: [F, G, H]}
    factor: 0.5
