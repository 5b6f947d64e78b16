# One run across machines (pip install -e ".[cluster]"): the cpu collector's settings, with its workers as Ray
# actors wherever the Ray cluster has room (dexvip.training.ray_collection). Each actor steps an env of
# worlds_per_worker worlds with a copy of the policy on the CPU; the learner is the process where the run
# starts, and pushes the weights to the actors after each update. Every machine needs the same checkout of
# dexvip at the same path, installed in the same environment (docs/cluster.md, "One run across machines (Ray)").
defaults:
  - cpu
  - _self_

backend: ray
# The Ray cluster: <head>:6379 (started with `ray start --head` on the head machine, joined by the others with
# `ray start --address=<head>:6379`), or auto for the cluster this machine has joined. null: a local Ray on
# this machine, started for the run (workers x num_cpus CPUs) and stopped after it.
address: null
# CPUs Ray reserves for each worker: one steps its worlds (physics_threads=1); with physics_threads=k, k.
num_cpus: 1
# Memory Ray reserves for each worker, in GiB (a scheduling reservation); null: none.
memory_gb: null
