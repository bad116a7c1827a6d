# Stocking weight (g) of each cage: the reference's first weight times a mean-1 lognormal
# factor exp(s z - s^2/2) (s dimensionless, ~ the relative sd), floored at the preset's w_floor.
# The reference itself stays nominal: it is the target.
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: stocking
temperature_offset_sd: 0.0
temperature_ar1_sd: 0.0
temperature_ar1_rho: 0.0
seasonal_amplitude: 0.0
seasonal_phase_day: 0.0
do_events: 0.0
do_event_days: 0
do_low: 0.0
do_high: 0.0
uia_events: 0.0
uia_event_days: 0
uia_low: 0.0
uia_high: 0.0
h_rel_sd: 0.0
kmin_rel_sd: 0.0
stocking_rel_sd: 0.2         # 20 % relative sd of the stocking weight
