# Sweeps as submitit jobs on this machine (no cluster), a dry run of hydra/launcher=slurm:
#   aquajax-train -m hydra/launcher=local agent.alpha=0.1,0.5
# Extends the hydra-submitit-launcher plugin's structured config `submitit_local` (named local.yaml, not
# submitit_local.yaml, so that it does not shadow the plugin's schema; see slurm.yaml).
# `hydra/launcher=submitit_local` also works and gives the plugin's own defaults.
# Every job of the sweep starts at once (submitit's local executor has no array_parallelism): keep sweeps
# small on this 2-core machine, or use hydra/launcher=joblib_2cores. cpus_per_task and mem_gb are not
# enforced locally; they are kept equal to slurm.yaml's so both presets describe the same jobs.
defaults:
  - submitit_local

timeout_min: 60            # per job, minutes; the job is killed past it
cpus_per_task: 2
mem_gb: 8
tasks_per_node: 1          # one Hydra job = one process
nodes: 1                   # the local executor supports one node only
gpus_per_node: 0           # CPU jobs (CUDA_VISIBLE_DEVICES is set empty); 1 to give each job the GPU
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # pickles and the jobs' stdout/stderr logs
