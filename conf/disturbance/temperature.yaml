# Water temperature of floating cages (ignored for tanks, whose temperature is an action), degC:
# a constant per-cage offset plus day-to-day AR(1) noise around the nominal forcing, clipped into
# the growth preset's [Tmin, Tmax] (thailand: [27.64, 31.76] C, i.e. 29.7 +- 2.06 C).
# Seasonal swing: off by default; e.g. seasonal_amplitude: 1.5 turns on a 365-day cosine of
# 1.5 C amplitude peaking on culture day seasonal_phase_day (negative: drawn uniformly per cage).
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: temperature
temperature_offset_sd: 0.5   # degC, sd of a per-cage constant offset
temperature_ar1_sd: 0.5      # degC, stationary sd of the daily AR(1) noise
temperature_ar1_rho: 0.8     # AR(1) day-to-day correlation (about 4.5 days memory)
seasonal_amplitude: 0.0      # degC; 0 = no seasonal swing (see above)
seasonal_phase_day: -1.0     # negative: peak day drawn uniformly over the year per cage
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
stocking_rel_sd: 0.0
