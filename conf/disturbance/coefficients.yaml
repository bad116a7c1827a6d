# Fish that differ from the calibrated model: per cage, the food-consumption coefficient h and
# the fasting-catabolism coefficient kmin are multiplied by mean-1 lognormal factors
# exp(s z - s^2/2) (dimensionless; s is the sd of the factor's log, ~ its relative sd).
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: coefficients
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
h_rel_sd: 0.1                # 10 % relative sd of h
kmin_rel_sd: 0.1             # 10 % relative sd of kmin
stocking_rel_sd: 0.0
