# Trajectory categories of the material estimator (paper Sect. 4.4, Table 1).
# Each category covers eta in (eta_min, eta_max] and is folded with the
# trajectory planned at its pliable end, eta_t = eta_max [1/m^3].
# eta_min of the stiffest category is that of Table 1's stiffest fabric
# (Chanel, 5.2e4), rounded down.
source: "paper Table 1 (four trajectories)"
length: 1.0   # [m] strip length the categories were designed for
categories:
  - {name: pliable, eta_t: 5.2e5, eta_min: 1.9e5, eta_max: 5.2e5}
  - {name: medium, eta_t: 1.9e5, eta_min: 1.0e5, eta_max: 1.9e5}
  - {name: firm, eta_t: 1.0e5, eta_min: 7.2e4, eta_max: 1.0e5}
  - {name: stiff, eta_t: 7.2e4, eta_min: 5.0e4, eta_max: 7.2e4}
