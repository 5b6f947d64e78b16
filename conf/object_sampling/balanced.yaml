# Ours, not the paper's: each training episode's object is drawn with weight 1 - s + smoothing, s the training
# success of that object's recent episodes in this collector process (an exponential mean over `episodes` of
# its episodes); objects grasped alike are drawn alike, and with smoothing 0.5 an object the policy fails
# while it grasps the others gets up to 3x the episodes of each of those (on three objects: up to 60% of the
# episodes). Evaluation draws its own objects and is unchanged. Why: on the quickstart's objects the policy
# learns the door knob and light bulb within 1M frames and the cup late, rarely or (under noise=heavy) not at
# all, with a third of the episodes (results/noise_heavy.md).
name: balanced
episodes: 100
smoothing: 0.5
