experiment: goals
name: goals-budget-v2
options:
  command: gargaml experiment goals --tasks FetchReach --name goals-budget-v2 --in-process
    --jobs 1 --no-tensorboard
  in_process: true
  bags: false
  jobs: 1
  updated: '2026-12-15T15:10:23Z'
runs:
- name: sac_her-Reach-s1
  algo: sac_her
  seed: 1
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 10
- name: gargaml-Reach-s1
  algo: gargaml
  seed: 1
  task: null
  tasks:
  - FetchReach
  eval_task: FetchReach
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 10
- name: sac_her-Reach-s2
  algo: sac_her
  seed: 2
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 10
- name: gargaml-Reach-s2
  algo: gargaml
  seed: 2
  task: null
  tasks:
  - FetchReach
  eval_task: FetchReach
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 10
- name: sac_her-Reach-s3
  algo: sac_her
  seed: 3
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 10
- name: gargaml-Reach-s3
  algo: gargaml
  seed: 3
  task: null
  tasks:
  - FetchReach
  eval_task: FetchReach
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 10
- name: sac_her-Reach-s4
  algo: sac_her
  seed: 4
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 10
- name: gargaml-Reach-s4
  algo: gargaml
  seed: 4
  task: null
  tasks:
  - FetchReach
  eval_task: FetchReach
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 10
- name: sac_her-Reach-s5
  algo: sac_her
  seed: 5
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 10
- name: gargaml-Reach-s5
  algo: gargaml
  seed: 5
  task: null
  tasks:
  - FetchReach
  eval_task: FetchReach
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchReach
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 10
