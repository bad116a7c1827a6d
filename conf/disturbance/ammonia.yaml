# High-ammonia episodes (cages and tanks): a Poisson number of episodes per culture period, each
# on a uniform start day for a fixed number of days, un-ionised ammonia UIA (mg/l) uniform in
# [uia_low, uia_high] during it. 0.06 mg/l is UIAcrit (v = 1); 0.7 mg/l halves growth (v ~ 0.52).
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: ammonia
temperature_offset_sd: 0.0
temperature_ar1_sd: 0.0
temperature_ar1_rho: 0.0
seasonal_amplitude: 0.0
seasonal_phase_day: 0.0
do_events: 0.0
do_event_days: 0
do_low: 0.0
do_high: 0.0
uia_events: 3.0              # expected episodes per culture period
uia_event_days: 3            # days per episode
uia_low: 0.06                # mg/l (= UIAcrit: v = 1)
uia_high: 0.7                # mg/l (UIAmax = 1.4: v = 0)
h_rel_sd: 0.0
kmin_rel_sd: 0.0
stocking_rel_sd: 0.0
