# Double Q-learning (aquajax/learners/double_q.py): two tables, a fair coin per step picks the one
# that learns, valued by the other at its own greedy action; acts on their sum. agent.* as Q-learning's.
name: double_q
