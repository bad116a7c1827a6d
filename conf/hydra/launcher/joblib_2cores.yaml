# Run sweep jobs two at a time (this machine has 2 cores): aquajax-train -m hydra/launcher=joblib_2cores ...
defaults:
  - joblib
n_jobs: 2
