"""The report of training and evaluation runs (``python -m dexvip.report dirs=[<sweep or run>,...]``): figures and
tables from run and sweep dirs.

A run dir holds ``metrics.jsonl`` (training) and/or ``eval/`` (``python -m dexvip.evaluate``); a sweep dir holds
runs at any depth. Runs group by method, reward and noise (from ``eval/results.json``, else
``.hydra/config.yaml``): a run whose reward is not its method's own is a variant, its own group
(``dexvip (reward aff_touch)``); the runs of a group are its seeds. Written to ``out_dir`` (default
``<first dir>/report``), described by ``README.md``:

- ``training_curves.png``: training success rate vs frames, one line per group (mean over seeds, ±1 std shaded);
- ``metrics.png``: the four metrics per method, mean ± std over seeds, noisy runs hatched beside clean ones
  (the paper's Fig. 5);
- ``tsne.png``: TSNE of the priors' human hand poses and of the robot's final hand poses (successful grasps of
  the reference method) with the priors' target poses (Supp. C);
- ``robustness.png``: success over object mass × scale per group (Supp. E.2);
- ``README.md``: first the summary table of mean ± std over seeds, ending with the line
  ``dexvip_vs_graff posture=<p> success=<p>`` (paired probabilities of improvement), then the paper's questions
  answered from the data (Posture, Success, speed of learning, Functionality), those figures, bootstrap
  confidence intervals over episodes, per-object results, paired comparisons of the reference method with the
  others (bootstrap interval of the mean paired difference and probability of improvement, TorchRL's
  ``paired_comparison``), each number with its seeds and episodes; the scripted oracle's results if
  ``oracle_results`` names them; last the command line and the runs' code versions;
- ``summary.csv``: mean and std over seeds of every metric per group.

Paired episodes: the same object and yaw of the same seed rank (the k-th seed of one group against the k-th
of the other), so they differ only by the method. Functionality and Posture pair the episodes
both methods grasped.
"""
