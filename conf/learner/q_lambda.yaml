# Watkins's Q(lambda) (aquajax/learners/q_lambda.py): Q-learning with eligibility traces, cut
# after an exploratory action, decaying by gamma * lambda per step; agent.* as Q-learning's.
name: q_lambda
trace_decay: 0.8           # lambda in [0, 1], one value per run (a grid may vary it); 0 = one-step Q-learning
traces: replacing          # replacing (a revisit sets the trace to 1) or accumulating (adds 1)
trace_length: 32           # steps a trace keeps (ring buffer per env); drops at most (gamma lambda)^32 <= 0.8^32 = 8e-4
