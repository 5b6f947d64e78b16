# @package _global_
# The paper's critic and update: the value shares the actor's encoder and reads the same (noisy) observations,
# every planned PPO minibatch step is taken, and the value is fitted by squared error.
critic:
  name: paper
agent:
  model:
    critic_inputs: observed
  ppo:
    max_kl: null
    critic_loss: l2
