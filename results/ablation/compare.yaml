experiment: compare
name: ablation
sources:
- label: inner step off
  dir: results/ablation-inner0
  sweep: ablation-inner0
  code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
  command: gargaml experiment goals --tasks FetchPush --algos gargaml --seeds 101
    102 103 --in-process --commit --jobs 1 --name ablation-inner0 --set inner_critic_lr=0
  finished: 3
  runs: 3
- label: budget inner step
  dir: results/ablation-budget
  sweep: ablation-budget
  code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
  command: gargaml experiment goals --tasks FetchPush --algos gargaml --seeds 101
    102 103 --in-process --commit --name ablation-budget
  finished: 3
  runs: 3
- label: paper rates
  dir: results/ablation-paper
  sweep: ablation-paper
  code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
  command: gargaml experiment goals --tasks FetchPush --algos gargaml --seeds 101
    102 103 --in-process --commit --jobs 2 --name ablation-paper --set meta_lr=0.005
    --set inner_grad_clip=null
  finished: 3
  runs: 3
arms:
- figure: fig2
  panel: FetchPush
  arm: inner step off
  seeds:
  - 101
  - 102
  - 103
  final_env_steps:
  - 260000
- figure: fig2
  panel: FetchPush
  arm: budget inner step
  seeds:
  - 101
  - 102
  - 103
  final_env_steps:
  - 260000
- figure: fig2
  panel: FetchPush
  arm: paper rates
  seeds:
  - 101
  - 102
  - 103
  final_env_steps:
  - 260000
