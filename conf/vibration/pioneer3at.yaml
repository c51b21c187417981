# Speed normalisation of the vibration cost of the pioneer3at, measured on the
# simulator: cost = a speed^b fitted on 1.7 s windows of gravel
# (world gravel_field, random_goals at [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7] m/s commanded, 40 s
# each). Read by trav_nets.data_modules.vibration.load_speed_normalisation;
# docs/simulation.md, 'Speed normalisation of the vibration cost'.
robot: pioneer3at
terrain_class: gravel
cost: amplitude_distance
window_s: 1.7
band_hz: [1.0, 30.0]
# measured with a one-off script since removed (docs/results/README.md); a fit from your own
# recordings today: trav-nets calibrate speed RECORDINGS --robot NAME (docs/simulation.md)
command: python benchmarks/vibration_speed_fit.py --out-dir /tmp/spectra/speedfit2 --write conf/vibration/pioneer3at.yaml
fits:
  amplitude_distance:
    a: 64.89680423267889
    b: 1.2397388753209282
    reference_speed_m_s: 0.4
    min_speed_m_s: 0.05
    n_used: 270
    n_excluded: 38
    rms_log_residual: 0.6898336689383654
    speed_range_m_s: [0.05249766030327244, 0.6622050377179041]
  band_power:
    a: 66.31595994904937
    b: 2.6907498641449803
    reference_speed_m_s: 0.4
    min_speed_m_s: 0.05
    n_used: 270
    n_excluded: 38
    rms_log_residual: 1.1660819720748783
    speed_range_m_s: [0.05249766030327244, 0.6622050377179041]
