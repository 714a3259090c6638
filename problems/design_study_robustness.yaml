# yaml-language-server: $schema=../cargo_opt/problems/cargo-opt.schema.json
# Which design buys the most robustness per unit of TCOT? The minimum-TCOT gait at 100 kg at
# every spring stiffness x foot radius of the 7 x 7 grid of problems/design_study.yaml (the NLP
# at the 2 mm hop bound, rho <= 0.95, each optimum verified), then, with each optimum's torque
# held fixed, its friction, payload and slope ranges over which the paper's success conditions
# still hold (and over which it still hops), by continuation of its orbit with every edge
# confirmed by runs, and its mean hops to failure on ground whose height changes by N(0, 1 mm^2)
# at every hop (a Markov chain on the stride map). The page shows TCOT_min against each margin,
# the Pareto fronts, and the paper's, the cheapest and the most robust designs side by side.
# Run with: cargo-opt solve problems/design_study_robustness.yaml
kind: design_study
description: TCOT_min against robustness over spring stiffness x foot radius (7 x 7) at 100 kg
grid:
  spring_stiffness: [1600, 1850, 2050, 2276, 2550, 2850, 3200]
  foot_radius: [0.30, 0.35, 0.42, 0.49, 0.55, 0.62, 0.70]
payloads: [100]
capacity: {cap: 100}
optimisation: {max_spectral_radius: 0.95, protocol_filter: report}
co_design: {objective: none}
robustness:
  payloads: [100]
  measures: [friction_range, payload_range, slope_range]
  rough_ground_sigma: 0.001
execution: {workers: 2}
# the quick form (cargo-opt solve --quick, and the tests): the paper's design and one stiffer
# spring, the friction range and the hops to failure
quick:
  description: the robustness design study's quick form, 2 x 1 designs at 100 kg
  grid: {spring_stiffness: [2276, 2550], foot_radius: [0.42]}
  robustness: {payloads: [100], measures: [friction_range], rough_ground_sigma: 0.001}
  execution: {workers: 1}
