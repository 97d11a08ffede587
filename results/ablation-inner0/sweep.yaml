experiment: goals
name: ablation-inner0
code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
options:
  command: gargaml experiment goals --tasks FetchPush --algos gargaml --seeds 101
    102 103 --in-process --commit --jobs 1 --name ablation-inner0 --set inner_critic_lr=0
  in_process: true
  bags: false
  jobs: 1
  updated: '2026-12-22T10:29:17Z'
runs:
- name: gargaml-Push-s101
  algo: gargaml
  seed: 101
  task: null
  tasks:
  - FetchPush
  eval_task: FetchPush
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets:
  - inner_critic_lr=0
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: gargaml-Push-s102
  algo: gargaml
  seed: 102
  task: null
  tasks:
  - FetchPush
  eval_task: FetchPush
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets:
  - inner_critic_lr=0
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: gargaml-Push-s103
  algo: gargaml
  seed: 103
  task: null
  tasks:
  - FetchPush
  eval_task: FetchPush
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets:
  - inner_critic_lr=0
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
