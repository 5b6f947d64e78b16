# @package _global_
# No shaping: the reward is the method's own terms with their own touch gate (the paper's setting).
shaping:
  name: none
