"""The affordance model of the paper (Sec. 3.2, GRAFF's): a network that predicts the binary affordance map
from the episode's first egocentric RGB-D frame. ``dataset`` renders its training data from the world,
``model`` is the network, ``training`` trains and scores it on held-out objects and yaws, ``predictor`` puts
a trained one in the world (``obs.affordance=predicted``); ``python -m dexvip.affordance
generate|train|evaluate|score`` runs them (``conf/affordance.yaml``)."""
