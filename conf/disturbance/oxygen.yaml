# Low-oxygen episodes (cages and tanks): a Poisson number of episodes per culture period, each
# on a uniform start day for a fixed number of days, DO (mg/l) uniform in [do_low, do_high]
# during it. [0.3, 1.0] mg/l spans DOmin..DOcrit of the presets: growth slows (sigma in [0, 1]).
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: oxygen
temperature_offset_sd: 0.0
temperature_ar1_sd: 0.0
temperature_ar1_rho: 0.0
seasonal_amplitude: 0.0
seasonal_phase_day: 0.0
do_events: 3.0               # expected episodes per culture period
do_event_days: 3             # days per episode
do_low: 0.3                  # mg/l (= DOmin: sigma = 0)
do_high: 1.0                 # mg/l (= DOcrit: sigma = 1)
uia_events: 0.0
uia_event_days: 0
uia_low: 0.0
uia_high: 0.0
h_rel_sd: 0.0
kmin_rel_sd: 0.0
stocking_rel_sd: 0.0
