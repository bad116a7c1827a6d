# Floating cage: the action is the feeding level; temperature is exogenous.
kind: cage
n_feed: 6                  # feeding levels on linspace(feed_min, feed_max) (authors' code: 6)
feed_min: 0.01             # Table 3: feeding action space [0.01, 1]
feed_max: 1.0
temperature: 29.7          # constant water temperature, degC (section 5.1)
n_temp: 1
temp_min: null
temp_max: null
DO: 5.0                    # dissolved oxygen, mg/l (non-limiting; see docs/model.md on "DO = 0.3")
UIA: 0.0                   # un-ionised ammonia, mg/l (non-limiting)
forcing_path: null         # CSV day,temperature[,DO,UIA] per culture day; replaces temperature/DO/UIA above
                           # (missing DO/UIA columns: non-limiting 5 / 0 mg/l); relative to the launch directory
# Valid domain of the growth preset: temperature in [Tmin, Tmax], DO > DOmin (sigma = 0 at or below),
# UIA < UIAmax (v = 0 at or above); thailand: [27.64, 31.76] C, DOmin 0.3, UIAmax 1.4 mg/l. Checked
# for temperature/DO/UIA and every day of forcing_path; a value outside is an error unless:
allow_out_of_range: false  # true: accept values outside the domain (what-if runs) with a warning naming each
stocking: 1000             # fish per cage, a whole number >= 1
step_days: 1.0             # days of growth integrated per daily decision (authors' code: 7)
substeps: 1                # integrator sub-steps per decision
integrator: euler          # euler (the paper) or rk4
# Values of the authors' public code for this system (used by mdp=authors_code).
authors_code:
  t_eps: 500.0
  stop_patience_per_state: 0.7
  temp_min: null
  temp_max: null
# Values of the tuned default learner for this system (used by mdp=tuned).
tuned:
  n_feed: 11               # 0.1 apart on [0.01, 1] where tracking needs f near 0.2
  t_eps: 1000.0
