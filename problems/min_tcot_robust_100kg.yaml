# yaml-language-server: $schema=../cargo_opt/problems/cargo-opt.schema.json
# A robust gait at 100 kg: one hip torque (A, f) whose periodic orbit meets every constraint
# of the minimum-TCOT NLP (Table II limits, 2 mm hop height, positive speed) at each of nine
# conditions, friction 0.25, 0.28, 0.31 x payload 95, 100, 105 kg, minimising the TCOT at the
# nominal ones (friction 0.28, 100 kg). Every scenario's gait is re-solved as an orbit and
# run by the simulator from standstill at its conditions; the page reports the price of
# robustness, the robust gait's nominal TCOT against the nominal optimum's.
# Writes result.json, table.csv and report.md.
# Run with: cargo-opt solve problems/min_tcot_robust_100kg.yaml
kind: min_tcot
description: the robust gait at 100 kg over friction 0.25-0.31 and payload 95-105 kg, every scenario verified
payload: 100
optimisation:
  scenarios:
    friction_coefficient: [0.25, 0.28, 0.31]
    payload_mass: [95, 100, 105]
  scenario_objective: nominal
# the quick form (cargo-opt solve --quick, and the tests): the two frictions alone
quick:
  optimisation:
    scenarios: {friction_coefficient: [0.25, 0.31], payload_mass: null}
