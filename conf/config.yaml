# aquajax default configuration: the paper's cage experiment (section 5, Tables 1-3).
# Every choice the paper leaves open is a named value here; see docs/configuration.md, "Where each choice lives".
# The schema (aquajax/config/schema.py, stored in Hydra's ConfigStore as base_config) types every key below
# and says what it allows: a key it lacks, or a value of the wrong type, fails when the config is composed.
defaults:
  - base_config            # the schema, first: everything below is composed onto its typed fields
  - _self_                 # then these values, so that the groups below (and mdp) override them
  - system: cage
  - growth: thailand
  - reward: l2
  - disturbance: none
  - learner: q_learning    # the learner (conf/learner/<name>.yaml: a table's, aquajax/learners/, or ppo, rejax's); mdp=tuned: q_lambda
  - mdp: tuned             # tuned | tracking | literal | authors_code: see docs/configuration.md

experiment: null           # name of the experiment (set by conf/experiment/*.yaml)
mdp_name: null             # set by the mdp preset (conf/mdp/*.yaml), recorded in the outputs
seed: 0                    # base seed; run i of the batch uses PRNGKey(seed) split into seeds keys
resume: false              # continue a killed run from the checkpoint in its directory (same configuration)
overwrite: false           # clear a run directory that holds results of another configuration

reference:
  path: null               # CSV with columns day,weight to track instead of the built-in Thailand curve
  first_day: 1             # built-in curve: first and last culture day (paper: 1..336)
  last_day: 336

# The learner is a config group: learner=q_learning (the paper's Algorithm 1) picks
# conf/learner/q_learning.yaml, whose learner.name is a learner of aquajax/learners/; the default
# mdp=tuned picks q_lambda (conf/mdp/tuned.yaml). Their hyperparameters are these:
agent:
  alpha: 0.1               # learning rate (Table 1)
  gamma: 0.8               # discount factor (Table 1)
  eps0: 0.9                # initial exploration probability (Table 1)
  t_eps: 6000.0            # exploration decay, episodes (eq. 14, Table 6)
  q_init: 0.0              # initial value of every Q entry (Algorithm 1: 0)
  q_init_max_feed: 0.0     # added to the largest-feeding actions' initial value (authors' code: 1)
  q_init_from: none        # none (q_init above), dp (the table DP's action values) or fine_dp (the fine DP's values
                           # on the table): a warm start, then learnt with eps0 as set (0: no exploration); docs/baselines.md

discretise:
  dw: 10.0                 # weight resolution, g (paper: 10)
  dt: 7                    # time resolution, days (paper: 7)
  w_min: null              # lower edge of the weight grid, g; null = the reference's stocking weight
  w_max: 400.0             # top of the weight grid, g (Table 3: [6, 400]); the open top bin starts at the first bin edge >= w_max

train:
  episodes: 15000          # maximum episodes per run (Table 3: 15000 cages, 30000 tanks)
  seeds: 10                # independent runs trained together in one vmapped call
  envs_per_run: 1          # envs feeding one table; 1 = the paper's sequential algorithm
  disturbance: false       # true: each env trains on its own cage drawn from the disturbance scenario (disturbance=all)
  disturbance_seed: 0      # seed of those cages (seed i of the batch draws from fold_in(PRNGKey(this), i))
  chunk: 250               # episodes per jitted chunk (progress is reported between chunks)
  episode_end: fixed       # fixed culture period, or last_bins (authors' code: last time and weight bin)
  max_steps: null          # steps per episode; null = the culture period (required to exceed it for last_bins)
  stop_patience: 1         # stop a run after this many consecutive episodes with an unchanged greedy policy (Algorithm 1: 1; 0 = never)
  stop_patience_per_state: null  # if set, patience = ceil(value * number of states) (authors' code: 0.7 cages, 1.2 tanks)
  stop_on: table           # what must stay unchanged: the greedy action of every state (table) or the greedy feeding plan over the culture period (plan)

# Numeric hyperparameter grid trained in the same compiled call as the seeds, e.g.
#   grid: {agent.alpha: [0.1, 0.5], agent.gamma: [0.5, 1.0]}
# Each point writes its own subdirectory point_NNN/ with the single-run outputs.
grid: {}

evaluate:
  harvest_at_last_bins: false  # greedy evaluation: hold the weight (no more feed) once the fish reaches the last time and weight bin, the authors' terminal rule
  unvisited: argmax  # what a table deploys where training never went: argmax (the paper's greedy policy, initial values included), nearest (tried actions only; an unvisited state takes the nearest visited weight bin's action) or model (tried actions only; an unvisited state takes the one-step model inverse's action); aquajax/tabular/policy.py, measured in docs/robustness.md

# Baselines evaluated after training on the same reference, system, forcing and reward (docs/baselines.md); [] for none, e.g. baselines=[oracle,dp]. Each writes its row of baselines.json.
#   oracle     open-loop optimal schedule (L-BFGS through the growth model): the upper bound
#   mpc        model predictive control, re-planning every day from the measured weight
#   dp         value iteration on the learner's own (weight bin, time bin) MDP
#   table_search  DP's table improved by local search along its greedy rollout: what a table can do
#   dp_fine    backward induction on a fine weight grid, same actions: the best feedback policy
#   farm_table a printed feeding table (% of body weight per day by weight class)
#   constant   the constant feeding level that reaches the reference's final weight
#   feedback   the farm table's shape, rescaled by weighing every weigh_every days: no model
#   inverse    each day, the grid action whose one-step model prediction is tomorrow's reference weight
#   inverse_continuous  the same with a continuous feeding level (bisection)
baselines: [oracle, mpc, dp, table_search, dp_fine, farm_table, constant, feedback, inverse, inverse_continuous]
baseline_options:
  max_iter: 500            # oracle: L-BFGS iterations per start
  tol: 1.0e-5              # oracle: stop once the gradient norm (logit space) is below this
  restarts: 5              # oracle: successive L-BFGS starts, each from the last solution
  mpc_window: 56           # MPC: days planned ahead every day (two 28-day sampling intervals)
  mpc_max_iter: 50         # MPC: L-BFGS iterations per day, warm-started from yesterday's plan
  mpc_tol: 1.0e-4
  dp_weights_per_bin: 16   # table DP: representative weights per weight bin (x every day of the time bin)
  dp_tol: 1.0e-6           # table DP: fixed-point tolerance per time bin
  search_sweeps: 2         # table search: passes over the days of the greedy rollout
  fine_dw: 0.25            # fine DP: weight grid spacing, g
  fine_range: [0.5, 1.5]   # fine DP: grid from 0.5 x the smallest to 1.5 x the largest reference weight
  farm_upper_g: null       # farm table: upper edge of each weight class, g; null = the built-in chart
  farm_percent: null       # farm table: ration of each class, % of body weight per day
  tank_temperature: null   # farm table, constant ration, feedback, inverse_continuous in tanks: degC; null = Topt within the tank's range
  weigh_every: 7           # feedback: steps (days) between weighings, day 0 included
  feedback_scale_range: [0.02, 1.0]  # feedback: multipliers c of the chart's rates searched (log-spaced), low and high
  feedback_scale_points: 48          # feedback: values of c searched
  feedback_gains: [0, 1, 2, 4, 8, 16, 32, 64]  # feedback: proportional gains k searched (with each c; least MAPE wins)
  feedback_factor_max: 2.0 # feedback: the weighing's correction factor at most (the ration at most doubled)

output:
  figures: true            # write growth.png and policy_improvement.png
  progress: true           # progress between chunks: a bar on a terminal, log lines otherwise

hydra:
  job:
    name: cli                # the run's log file: cli.log
  job_logging:               # everything a run says: plain lines on the console, timestamped in cli.log
    formatters:
      console:
        format: '%(message)s'
      file:
        format: '[%(asctime)s][%(name)s][%(levelname)s] %(message)s'
    handlers:
      console:
        formatter: console
      file:
        formatter: file
  help:
    app_name: aquajax-train
    header: |
      aquajax-train: learns feeding (cages) and feeding + temperature (tanks) policies that make Nile
      tilapia follow a growth curve (Chahid et al. 2021): batched tabular learners (Q-learning,
      Q(lambda), double Q, expected SARSA, Dyna-Q) or rejax's PPO on the continuous weight, each judged
      beside the yardsticks (the oracle's optimal control, MPC, the table and fine-grid DPs, table
      search, the farm feeding table, a constant ration, the weighing-driven chart, the model inverse).
    footer: |
      Examples:
        aquajax-train                                        # default cage run, 10 seeds, with baselines
        aquajax-train system=tank train.episodes=30000       # tanks
        aquajax-train mdp=literal baselines=[]               # the paper read literally, no baselines
        aquajax-train '+grid={agent.alpha: [0.1, 0.5]}'      # a numeric grid in one compiled call
        aquajax-train -m reward=l2,l1 hydra/launcher=joblib_2cores  # a sweep, 2 jobs at a time
        aquajax-train +experiment=paper_table5 mdp=tracking  # a paper table (docs/reproduction.md)
        aquajax-train learner=ppo                            # deep RL from rejax (the [deeprl] extra)
        aquajax-train resume=true hydra.run.dir=DIR          # continue a killed run
      Outputs: the Hydra run directory (metrics.json, baselines.json, q_tables.npz or policy_params.npz,
      schedule.csv, figures).
      Any value: key=value (see conf/config.yaml); Hydra's own options: --hydra-help.
    template: |
      ${hydra.help.header}
      Config groups (choose one with group=option):
      $APP_CONFIG_GROUPS
      Main settings: seed, resume, overwrite, reference.*, system.*, growth.*, reward.*, learner, mdp,
      discretise.*, agent.*, train.*, grid, baselines, baseline_options.*, evaluate.*, output.*

      ${hydra.help.footer}
