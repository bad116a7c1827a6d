"""A resolved setup trained and judged: tables (``pipeline``) and rejax's deep agents
(``deeprun``), each beside the baselines."""
