"""The experiment runner: the paper's two experiments as sweeps of `gargaml train` (docs/EXPERIMENTS.md).

    spec.py         RunSpec: one run's labels, train arguments and planned epochs; goals_runs / tasks_runs
    sweep.py        the sweep on disk: manifest, run states, results folder, git commits
    runner.py       the parallel, resumable scheduler of train processes (one ROS domain each)
    stats.py        rliable: final success, AUC, IQM + stratified-bootstrap CIs, probability of improvement
    report.py       a results folder -> curves / stats / improvement tables and summary.md
    plots.py        matplotlib figures (Figure 2, Figure 3, pre-training; IQM intervals)
    video.py        evaluation episodes rendered offscreen to GIF
    cli.py          `gargaml experiment goals | tasks | plot | status | video | tensorboard`

stats, report and plots import neither ROS nor torch. The TensorBoard writer and the metrics.csv
reader are one level down (../tensorboard.py, ../metrics_csv.py): `gargaml train` uses them too.
"""
