experiment: goals
name: goals-fair
code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
options:
  command: gargaml experiment goals --tasks FetchReach FetchPush FetchPickAndPlace
    --in-process --commit --jobs 2 --name goals-fair
  in_process: true
  bags: false
  jobs: 2
  updated: '2026-12-22T10:29:11Z'
runs:
- name: sac_her-Reach-s101
  algo: sac_her
  seed: 101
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
- name: gargaml-Reach-s101
  algo: gargaml
  seed: 101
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
- name: sac_her-Reach-s102
  algo: sac_her
  seed: 102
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
- name: gargaml-Reach-s102
  algo: gargaml
  seed: 102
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
- name: sac_her-Reach-s103
  algo: sac_her
  seed: 103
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
- name: gargaml-Reach-s103
  algo: gargaml
  seed: 103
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
- name: sac_her-Reach-s104
  algo: sac_her
  seed: 104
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
- name: gargaml-Reach-s104
  algo: gargaml
  seed: 104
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
- name: sac_her-Reach-s105
  algo: sac_her
  seed: 105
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
- name: gargaml-Reach-s105
  algo: gargaml
  seed: 105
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
- name: sac_her-Push-s101
  algo: sac_her
  seed: 101
  task: FetchPush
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
    panel: FetchPush
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 130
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
  sets: []
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: sac_her-Push-s102
  algo: sac_her
  seed: 102
  task: FetchPush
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
    panel: FetchPush
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 130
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
  sets: []
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: sac_her-Push-s103
  algo: sac_her
  seed: 103
  task: FetchPush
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
    panel: FetchPush
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 130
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
  sets: []
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: sac_her-Push-s104
  algo: sac_her
  seed: 104
  task: FetchPush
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
    panel: FetchPush
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 130
- name: gargaml-Push-s104
  algo: gargaml
  seed: 104
  task: null
  tasks:
  - FetchPush
  eval_task: FetchPush
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: sac_her-Push-s105
  algo: sac_her
  seed: 105
  task: FetchPush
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
    panel: FetchPush
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 130
- name: gargaml-Push-s105
  algo: gargaml
  seed: 105
  task: null
  tasks:
  - FetchPush
  eval_task: FetchPush
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPush
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 65
- name: sac_her-PickAndPlace-s101
  algo: sac_her
  seed: 101
  task: FetchPickAndPlace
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
    panel: FetchPickAndPlace
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 200
- name: gargaml-PickAndPlace-s101
  algo: gargaml
  seed: 101
  task: null
  tasks:
  - FetchPickAndPlace
  eval_task: FetchPickAndPlace
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 100
- name: sac_her-PickAndPlace-s102
  algo: sac_her
  seed: 102
  task: FetchPickAndPlace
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
    panel: FetchPickAndPlace
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 200
- name: gargaml-PickAndPlace-s102
  algo: gargaml
  seed: 102
  task: null
  tasks:
  - FetchPickAndPlace
  eval_task: FetchPickAndPlace
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 100
- name: sac_her-PickAndPlace-s103
  algo: sac_her
  seed: 103
  task: FetchPickAndPlace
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
    panel: FetchPickAndPlace
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 200
- name: gargaml-PickAndPlace-s103
  algo: gargaml
  seed: 103
  task: null
  tasks:
  - FetchPickAndPlace
  eval_task: FetchPickAndPlace
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 100
- name: sac_her-PickAndPlace-s104
  algo: sac_her
  seed: 104
  task: FetchPickAndPlace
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
    panel: FetchPickAndPlace
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 200
- name: gargaml-PickAndPlace-s104
  algo: gargaml
  seed: 104
  task: null
  tasks:
  - FetchPickAndPlace
  eval_task: FetchPickAndPlace
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 100
- name: sac_her-PickAndPlace-s105
  algo: sac_her
  seed: 105
  task: FetchPickAndPlace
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
    panel: FetchPickAndPlace
    method: sac_her
    column: test_success
  role: train
  planned_epochs: 200
- name: gargaml-PickAndPlace-s105
  algo: gargaml
  seed: 105
  task: null
  tasks:
  - FetchPickAndPlace
  eval_task: FetchPickAndPlace
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig2
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: train
  planned_epochs: 100
