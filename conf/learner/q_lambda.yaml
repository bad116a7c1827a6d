# Watkins's Q(lambda) (aquajax/learners/q_lambda.py): Q-learning with eligibility traces, cut
# after an exploratory action, decaying by gamma * lambda per step; agent.* as Q-learning's.
# Its settings, their defaults and ranges are the module's SETTINGS: learner.trace_decay (lambda,
# 0.8, one value per run: a grid may vary it), learner.traces (replacing), learner.trace_length (32).
name: q_lambda
