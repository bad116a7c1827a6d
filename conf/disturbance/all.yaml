# Every disturbance at once, each as in its own scenario file: temperature offset + AR(1) noise
# (degC, cages only), low-oxygen and high-ammonia episodes (mg/l, days), 10 % h and kmin, 20 %
# stocking weight (relative sds, dimensionless). Kinds draw independently of each other.
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: all
temperature_offset_sd: 0.5   # degC
temperature_ar1_sd: 0.5      # degC
temperature_ar1_rho: 0.8
seasonal_amplitude: 0.0      # degC; e.g. 1.5 to add a seasonal swing
seasonal_phase_day: -1.0     # negative: peak day drawn uniformly per cage
do_events: 3.0
do_event_days: 3
do_low: 0.3                  # mg/l
do_high: 1.0                 # mg/l
uia_events: 3.0
uia_event_days: 3
uia_low: 0.06                # mg/l
uia_high: 0.7                # mg/l
h_rel_sd: 0.1
kmin_rel_sd: 0.1
stocking_rel_sd: 0.2
