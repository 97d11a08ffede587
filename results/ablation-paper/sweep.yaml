experiment: goals
name: ablation-paper
code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
options:
  command: gargaml experiment goals --tasks FetchPush --algos gargaml --seeds 101
    102 103 --in-process --commit --jobs 2 --name ablation-paper --set meta_lr=0.005
    --set inner_grad_clip=null
  in_process: true
  bags: false
  jobs: 2
  updated: '2026-12-22T13:29:08Z'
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
  - meta_lr=0.005
  - inner_grad_clip=null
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
  - meta_lr=0.005
  - inner_grad_clip=null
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
  - meta_lr=0.005
  - inner_grad_clip=null
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
