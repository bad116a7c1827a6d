# Expected SARSA (aquajax/learners/expected_sarsa.py): the target's next value is its expectation
# under the episode's epsilon-greedy policy (agent.eps0, agent.t_eps); agent.* as Q-learning's.
name: expected_sarsa
