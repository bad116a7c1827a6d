# The paper's learner (Algorithm 1): one-step Q-learning of a table, epsilon-greedy exploration.
# Its hyperparameters are the agent.* keys (alpha, gamma, eps0, t_eps, q_init, q_init_max_feed).
# A learner is one module of aquajax/learners/ plus one file here naming it: learner=<name>.
name: q_learning           # a name of aquajax.learners.NAMES
