# Tank on land: the action is a (feeding level, water temperature) pair.
kind: tank
n_feed: 7                  # feeding levels on linspace(feed_min, feed_max) (authors' code: 7)
feed_min: 0.01
feed_max: 1.0
temperature: 29.7          # unused by tanks (the temperature is an action)
n_temp: 7                  # temperature levels on linspace(temp_min, temp_max) (authors' code: 7)
temp_min: 29.6             # Table 3: temperature action space [29.6, 30.7] C
temp_max: 30.7
DO: 5.0
UIA: 0.0
forcing_path: null         # CSV day[,temperature][,DO][,UIA] per culture day; its DO/UIA replace those above
                           # (missing: non-limiting 5 / 0 mg/l); a temperature column is ignored (warning),
                           # the temperature being an action; relative to the launch directory
# Valid domain of the growth preset: DO > DOmin (sigma = 0 at or below), UIA < UIAmax (v = 0 at or
# above); thailand: DOmin 0.3, UIAmax 1.4 mg/l (temp_min/temp_max must lie in [Tmin, Tmax]).
# Checked for DO/UIA and every day of forcing_path; a value outside is an error unless:
allow_out_of_range: false  # true: accept DO/UIA outside the domain (what-if runs) with a warning naming each
stocking: 1000             # fish per tank, a whole number >= 1
step_days: 1.0
substeps: 1
integrator: euler
# Values of the authors' public code for this system (used by mdp=authors_code):
# temperatures linspace(Tmin + 2, Tmax - 1) of the thailand calibration.
authors_code:
  t_eps: 200.0
  stop_patience_per_state: 1.2
  temp_min: 29.64
  temp_max: 30.76
# Values of the tuned default learner for this system (used by mdp=tuned).
tuned:
  n_feed: 7
  t_eps: 1500.0
