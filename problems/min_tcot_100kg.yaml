# yaml-language-server: $schema=../cargo_opt/problems/cargo-opt.schema.json
# The minimum-TCOT gait at 100 kg payload as a nonlinear program, instead of the paper's
# brute-force map (Figs. 5-6A): minimise TCOT over the hip torque amplitude and frequency
# and the periodic orbit (multiple shooting), subject to the hybrid and periodicity
# constraints, the Table II limits, a 2 mm hop height and positive speed (IPOPT, exact
# Jacobians through CVODES). The optimum is then re-solved as an orbit, its Floquet
# multipliers computed, and the paper's protocol run from standstill at the optimum must
# settle onto it with TCOT within 0.5 %. Writes result.json, table.csv and report.md.
# Run with: cargo-opt solve problems/min_tcot_100kg.yaml
kind: min_tcot
description: the minimum-TCOT gait at 100 kg by optimisation, verified by the paper's protocol
payload: 100
optimisation:
  min_hop_height: 0.002
# the quick form (cargo-opt solve --quick, and the tests): at most 100 IPOPT iterations
quick:
  optimisation: {max_iterations: 100}
