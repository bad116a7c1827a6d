# Dyna-Q (aquajax/learners/dyna_q.py): Q-learning plus planning updates from a table model of the
# last outcome seen per (state, action), the planned pairs drawn uniformly from those seen.
# Its setting is the module's SETTINGS: learner.planning_steps (5 planning updates per env step; 0 = Q-learning).
name: dyna_q
