# No disturbance: every cage or tank sees the nominal model (forcing, Table 2 coefficients,
# stocking at the reference's first weight). Units: degC, days, mg/l; relative sds dimensionless.
# Keys are the fields of aquajax.sim.disturbance.Scenario; a zero sd, amplitude or event rate switches that kind off.
name: none
temperature_offset_sd: 0.0   # degC, sd of a per-cage constant offset (cages only)
temperature_ar1_sd: 0.0      # degC, stationary sd of daily AR(1) noise (cages only)
temperature_ar1_rho: 0.0     # AR(1) day-to-day correlation, in [0, 1)
seasonal_amplitude: 0.0      # degC, amplitude of a 365-day sinusoidal swing (cages only)
seasonal_phase_day: 0.0      # culture day where the swing peaks; negative = drawn uniformly per cage
do_events: 0.0               # expected low-oxygen episodes per culture period (Poisson, <= 8)
do_event_days: 0             # days per episode
do_low: 0.0                  # mg/l, DO during an episode, uniform in [do_low, do_high]
do_high: 0.0
uia_events: 0.0              # expected high-ammonia episodes per culture period (Poisson, <= 8)
uia_event_days: 0            # days per episode
uia_low: 0.0                 # mg/l, UIA during an episode, uniform in [uia_low, uia_high]
uia_high: 0.0
h_rel_sd: 0.0                # sd of log of the per-cage factor on h (food consumption)
kmin_rel_sd: 0.0             # sd of log of the per-cage factor on kmin (fasting catabolism)
stocking_rel_sd: 0.0         # sd of log of the per-cage factor on the stocking weight
