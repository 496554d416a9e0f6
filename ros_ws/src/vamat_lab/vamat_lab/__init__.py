"""Experiments on the vamat cell: the main job, the study, pools, priors, vamat-1k and run reports."""
