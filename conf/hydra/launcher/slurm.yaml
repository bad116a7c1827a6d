# SLURM sweeps with this project's defaults, one sbatch array task per sweep job:
#   aquajax-train -m hydra/launcher=slurm hydra.launcher.partition=<yours> train.seeds=10 agent.alpha=0.1,0.5
# Extends the hydra-submitit-launcher plugin's structured config `submitit_slurm` (so its field names and
# types are checked). This file is deliberately not named submitit_slurm.yaml: a file of the plugin's name
# would shadow its schema and hit Hydra's deprecated "automatic schema matching" (a warning on every run;
# a file that lists itself in its defaults recurses). `hydra/launcher=submitit_slurm` still works and gives
# the plugin's own defaults (no CPU or memory request, 60 min).
# Jobs run `sys.executable` on the compute nodes: the virtual environment and the sweep dir must sit on
# a filesystem the nodes share. Any sbatch option the plugin lacks goes in additional_parameters, e.g.
#   +hydra.launcher.additional_parameters.mail-type=END
defaults:
  - submitit_slurm

partition: null            # your cluster's partition: set it on the command line (null = the cluster's default)
timeout_min: 60            # per job, minutes; the default run (10 seeds, baselines) takes about a minute on 2 cores
cpus_per_task: 2           # one run vmaps its seeds (and grid points) in one XLA program; 2 cores is plenty
mem_gb: 8                  # per node; the tables, baselines and figures of one run fit well within this
tasks_per_node: 1          # one Hydra job = one process; do not raise (every task would run the same job)
nodes: 1
gpus_per_node: null        # CPU jobs; for a GPU set gpus_per_node=1 (and install jax[cuda] in the venv)
array_parallelism: 16      # at most this many sweep jobs run at once (the plugin's default is 256)
max_num_timeout: 0         # no requeue on timeout: a run does not checkpoint, so it would start again
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # sbatch scripts, pickles and the jobs' stdout/stderr logs
