# SLURM through Hydra's submitit launcher (pip install -e ".[cluster]"): a multirun submits one job per run,
# as one job array, e.g.
#   python -m dexvip.train -m experiment=paper method=dexvip,graff seed=0..3 hydra/launcher=slurm \
#     hydra.launcher.partition=<partition>
# Each job gets resume=auto unless the command line sets resume (conf/config.yaml's hydra.callbacks), so a job
# that submitit requeues after a preemption or near its time limit continues its own folder's checkpoint.
# Every value below is overridable the same way (hydra.launcher.<key>=...), and so are the plugin's other
# keys (qos, account, constraint, setup, additional_parameters, signal_delay_s, ...).
defaults:
  - submitit_slurm

# null: the cluster's default partition.
partition: null
# Time limit of each job, in minutes. signal_delay_s (120) before it SLURM sends USR2, and submitit requeues
# the job, which resumes from its last checkpoint.
timeout_min: 1440
# Requeues after reaching the time limit (the plugin's 0 would let a timed-out job end unfinished); requeues
# after a preemption do not count.
max_num_timeout: 20
# One core per collector process (each steps its worlds on one thread; the PPO update runs while they wait).
# Read from the sweep's config before its sweep overrides: set it by hand in a sweep over collector.workers.
cpus_per_task: ${collector.workers}
# null: none (the CPU build of torch is pinned); e.g. 1 with device=cuda and a CUDA build of torch.
gpus_per_node: null
# Memory per node, in GB; null: the partition's default.
mem_gb: null
# The job array's name in squeue.
name: dexvip-${hydra.runtime.choices.experiment}
