# The paper's observations: the motor stream plus egocentric RGB, depth and affordance map.
name: visual
visual: true
image_size: 64
# ground_truth: the map splats the object's own affordance points; predicted: points sampled from the
# affordance model's mask of the episode's first frame (the paper's), read from affordance_model.
affordance: ground_truth
affordance_model: ${oc.env:DEXVIP_ASSETS,assets}/affordance/model.pt
