# yaml-language-server: $schema=../cargo_opt/problems/cargo-opt.schema.json
# The robust co-design over 0-150 kg: the spring stiffness and foot radius (0.5-2x Table I,
# 0.25-0.7 m) minimising the mean TCOT over the payloads when every payload's one hip torque
# must also keep its periodic orbit within every constraint (Table II limits, 2 mm hop height,
# positive speed, rho <= 0.95) at friction 0.25 and 0.31 as well as the nominal 0.28. The
# baseline is the same robust gaits at the paper's design. Every gait is then verified by
# simulation from standstill, and the co-designed and the paper's design's gaits are measured
# with their torque held fixed: friction and payload ranges keeping the paper's success
# conditions (and hopping), each edge confirmed by runs.
# Writes result.json, table.csv, co_design_tcot.png/svg and report.md.
# Run with: cargo-opt solve problems/co_design_robust.yaml
kind: co_design
description: the co-design over 0-150 kg with robust gaits (friction 0.25-0.31), its margins against the paper's design
payloads: [0, 50, 100, 150]
objective: mean
optimisation:
  max_spectral_radius: 0.95
  scenarios: {friction_coefficient: [0.25, 0.31]}
robustness:
  payloads: [0, 50, 100, 150]
  measures: [friction_range, payload_range]
# the quick form (cargo-opt solve --quick, and the tests): 50 and 100 kg, the friction range
# at 100 kg
quick:
  description: the robust co-design's quick form, 50 and 100 kg, margins at 100 kg
  payloads: [50, 100]
  robustness: {payloads: [100], measures: [friction_range]}
