# @package _global_
# Ours, not the paper's, the same for every method: an asymmetric actor-critic with a bounded update.
# - agent.model.critic_inputs=true_state_shared_encoder: the value runs the actor's encoder (the same
#   parameters) over the noise-free values of the noised observations; the actor, and so the evaluated
#   policy, still sees the noise. Without noise (or before the quickstart's noise schedule starts it) it is
#   the paper's critic, bit for bit. Under noise=heavy the paper's critic, fitting returns to noisy inputs, left
#   the quickstart's training success at 0.49-0.83x the noise-free run's per window (seeds 0-3).
# - agent.ppo.max_kl=0.1: an update ends at the first minibatch (after the first) whose approximate KL from
#   the collecting policy exceeds 0.1. Without it, the true-state critic's seed 0 collapsed once the noise
#   came (one update's KL 0.2, success 0 from then on).
# - agent.ppo.critic_loss=smooth_l1 (Huber): the value's gradient on a large error is bounded. Under R_aff's
#   grasp bonus (shaping=cpu) returns and value errors are several times larger, and under the squared error
#   one seed's critic loss rose 14 -> 205 in 32k frames and the gradient through the shared encoder undid a
#   policy at 0.80 training success (0.0 at the end); with the bonus over seeds 0-3 the main job scored
#   100.0, 60.0, 93.3, 100.0 under Huber.
# Measured: results/noise_heavy.md, results/learning.
critic:
  name: asymmetric
agent:
  model:
    critic_inputs: true_state_shared_encoder
  ppo:
    max_kl: 0.1
    critic_loss: smooth_l1
