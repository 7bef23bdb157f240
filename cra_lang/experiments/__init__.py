"""Experiments: many (algorithm, seed) runs of `cra train` and what is made of them.

config (ExperimentConfig, identity and merge on --resume, versions) -> run (one run: validate,
train_run) -> backends (in process, local pool, Ray; run_experiment) -> results (the directory:
config.json, seed files, atomic writes) -> summary (bootstrap CIs over seeds); stats, plots.
"""
