# yaml-language-server: $schema=../cargo_opt/problems/cargo-opt.schema.json
# Fig. 4A of the paper: the successful run with the lowest cyclic deviation D_c at
# 100 kg payload, A_hip = 18 N m, f_hip = 2.62 Hz. The paper's protocol: start at rest
# in the static equilibrium, apply the torque for 50 cycles, analyse the last 25.
# Writes the classification and summary (result.json), the per-step metrics
# (steps.csv: touchdown states q3, q4 for D_c, duty factor, hop height, ...) and the
# per-cycle metrics (cycles.csv), the phase plots of Fig. 4 (phase_plot.png), the COM path
# and foot clearance of Fig. 12 (com_path.png), time series (time_series.png) and an
# animation (run.gif). Run with: cargo-opt solve problems/fig4_phase_plot.yaml
kind: simulation
description: one run at 100 kg, A = 18 N m, f = 2.62 Hz, the paper's lowest-D_c run (Fig. 4A)
payload: 100
amplitude: 18
frequency: 2.62
protocol:
  cycles: 50
  analysed: 25
# the quick form (cargo-opt solve --quick, and the tests): 8 cycles, the last 4 analysed
quick:
  protocol: {cycles: 8, analysed: 4}
  animation: {cycles: 1, fps: 10}
