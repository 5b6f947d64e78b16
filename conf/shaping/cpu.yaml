# @package _global_
# Shaping for a CPU budget (ours, not the paper's), the same for every method: it sets reward weights and the
# touch gate after the method has chosen its reward, so method=graff under it is GRAFF's reward plus these.
# - R_lift (weight 20): pays for every centimetre the grasped object rises; R_succ pays as much for an
#   object scooped onto fingers lying on the table as for one held in the air.
#   Paid in full until 1.0M training frames, then only while the hand is off the table (lift_on_table,
#   lift_on_table_from): a policy finds its first grasps with the hand propped on the table, and paid less
#   there from the first frame, one of two seeds never grasped; paid in full throughout, two of three seeds
#   kept the prop. Over seeds 0-2 the switch changed lift by +0.0, +66.7, +65.0 and success by +0.0, +0.0,
#   +1.7; seed 3, whose first grasps came at 1.5M frames without it, grasped nothing under it (26.7 -> 0.0)
#   (results/learning).
# - R_aff's grasp bonus (reward.aff_grasp_bonus, 20; only where the method has R_aff): while the object is
#   grasped, 20 x exp(-max(0, d - 3 cm) / 2 cm) a step, d the hand points' mean distance (m) to the affordance
#   region, paid on the table as R_lift. The paper's R_aff, a penalty, pays where on the object a grasp sits
#   about 1% of the return. With it (and the Huber critic loss of critic=asymmetric) the main job scored
#   100.0, 60.0, 93.3, 100.0 over seeds 0-3, against 100.0, 66.7, 66.7, 0.0 without; the cup 20, 0, 17, 20 /20
#   against 20, 0, 0, 0 (results/learning).
# - R_table (weight 1): -1 while the hand touches the table, a local optimum of R_aff and R_touch.
# - R_reach (weight 1): minus how far (m) the hand is beyond 10 cm of the object's centre of mass. Without it a
#   success-only reward (noprior, dapg) and R_touch pay a hand that leaves as much as one that hovers by the
#   object, and R_table makes leaving the better return (tests/rewards/test_landscape.py pins the order
#   grasp > hover > flee, grasp > knock-off, grasp > scoop for every method).
# - the touch gate of R_touch and R_pose at 10% of the sensors instead of the paper's 30%, which a policy that
#   has not yet learned to wrap the object never reaches (so the hand-pose prior would never act).
shaping:
  name: cpu
reward:
  lift: 20.0
  lift_on_table: 0.0
  lift_on_table_from: 1000000
  aff_grasp_bonus: 20.0
  table: 1.0
  reach: 1.0
  reach_radius: 0.1
  touch_fraction_threshold: 0.1
