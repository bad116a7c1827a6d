"""Tabular machinery: the state grid (``discretise``), one-transition TD maths (``qlearning``),
the batch's flat table layout (``table``), XLA:CPU tuning (``kernels``) and what a trained table
deploys (``policy``)."""
