# The paper's protocol (Sec. 4, Supp. E.2, G).
episodes_per_object: 100
# Success: grasped at every one of the last 50 of 200 steps.
success_window: 50
# Stability: 1 N on the object in each of six directions, 50 steps each, while the policy acts.
perturbation_force: 1.0
perturbation_steps: 50
# Functionality: mean distance (m) from the hand points to their nearest ground-truth affordance point at the
# last step, at most this. The paper defines neither threshold: both are this project's choices (the scripted
# oracle, whose rules grasp at the region, scores 75.6 under it: results/oracle/README.md).
functionality_threshold: 0.03
# Posture: 100 * max(0, 1 - mean |joint error| / scale); 0 at this mean error (degrees) or more (ours too).
posture_scale_deg: 45.0
workers: 1
after_training: true
after_training_episodes_per_object: 4
# The policy evaluated after training (ours; the paper evaluates its final policy): 1 is the final one; k > 1
# picks, among the run's newest k kept checkpoints (checkpoints_kept >= k), the one of highest success on
# selection_episodes_per_object validation episodes per object at yaws between the test yaws (the midpoints
# of equal intervals of [0°, 180°]), the later one on a tie.
select_from: 1
selection_episodes_per_object: 10
