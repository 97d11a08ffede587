experiment: tasks
name: tasks-fair
code_commit: 57aa4b315f552595624798cf7731dbccf6d978c1
options:
  command: gargaml experiment tasks --in-process --commit --jobs 2 --name tasks-fair
  in_process: true
  bags: false
  jobs: 2
  updated: '2026-12-22T16:25:18Z'
runs:
- name: pretrain-gargaml-s101
  algo: gargaml
  seed: 101
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: gargaml
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: gargaml
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 50
- name: pretrain-mtl-s101
  algo: mtl
  seed: 101
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: mtl
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: mtl
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: mtl
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 300
- name: pretrain-gargaml-s102
  algo: gargaml
  seed: 102
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: gargaml
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: gargaml
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 50
- name: pretrain-mtl-s102
  algo: mtl
  seed: 102
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: mtl
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: mtl
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: mtl
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 300
- name: pretrain-gargaml-s103
  algo: gargaml
  seed: 103
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: gargaml
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: gargaml
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 50
- name: pretrain-mtl-s103
  algo: mtl
  seed: 103
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: mtl
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: mtl
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: mtl
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 300
- name: pretrain-gargaml-s104
  algo: gargaml
  seed: 104
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: gargaml
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: gargaml
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 50
- name: pretrain-mtl-s104
  algo: mtl
  seed: 104
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: mtl
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: mtl
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: mtl
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 300
- name: pretrain-gargaml-s105
  algo: gargaml
  seed: 105
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: gargaml
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: gargaml
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 50
- name: pretrain-mtl-s105
  algo: mtl
  seed: 105
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3_pretrain
    panel: FetchReach
    method: mtl
    column: test_success_FetchReach
  - figure: fig3_pretrain
    panel: FetchPush
    method: mtl
    column: test_success_FetchPush
  - figure: fig3_pretrain
    panel: FetchPickAndPlace
    method: mtl
    column: test_success_FetchPickAndPlace
  role: pretrain
  planned_epochs: 300
- name: finetune-Slide-from-gargaml-s101
  algo: sac_her
  seed: 101
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-mtl-s101
  algo: sac_her
  seed: 101
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-scratch-s101
  algo: sac_her
  seed: 101
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-gargaml-s102
  algo: sac_her
  seed: 102
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-mtl-s102
  algo: sac_her
  seed: 102
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-scratch-s102
  algo: sac_her
  seed: 102
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-gargaml-s103
  algo: sac_her
  seed: 103
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-mtl-s103
  algo: sac_her
  seed: 103
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-scratch-s103
  algo: sac_her
  seed: 103
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-gargaml-s104
  algo: sac_her
  seed: 104
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-mtl-s104
  algo: sac_her
  seed: 104
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-scratch-s104
  algo: sac_her
  seed: 104
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-gargaml-s105
  algo: sac_her
  seed: 105
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-from-mtl-s105
  algo: sac_her
  seed: 105
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Slide-scratch-s105
  algo: sac_her
  seed: 105
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 250
- name: finetune-Reach-from-gargaml-s101
  algo: sac_her
  seed: 101
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-mtl-s101
  algo: sac_her
  seed: 101
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-scratch-s101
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
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-gargaml-s102
  algo: sac_her
  seed: 102
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-mtl-s102
  algo: sac_her
  seed: 102
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-scratch-s102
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
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-gargaml-s103
  algo: sac_her
  seed: 103
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-mtl-s103
  algo: sac_her
  seed: 103
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-scratch-s103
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
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-gargaml-s104
  algo: sac_her
  seed: 104
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-mtl-s104
  algo: sac_her
  seed: 104
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-scratch-s104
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
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-gargaml-s105
  algo: sac_her
  seed: 105
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-from-mtl-s105
  algo: sac_her
  seed: 105
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Reach-scratch-s105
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
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 10
- name: finetune-Push-from-gargaml-s101
  algo: sac_her
  seed: 101
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-mtl-s101
  algo: sac_her
  seed: 101
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-scratch-s101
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
  - figure: fig3
    panel: FetchPush
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-gargaml-s102
  algo: sac_her
  seed: 102
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-mtl-s102
  algo: sac_her
  seed: 102
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-scratch-s102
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
  - figure: fig3
    panel: FetchPush
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-gargaml-s103
  algo: sac_her
  seed: 103
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-mtl-s103
  algo: sac_her
  seed: 103
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-scratch-s103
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
  - figure: fig3
    panel: FetchPush
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-gargaml-s104
  algo: sac_her
  seed: 104
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-mtl-s104
  algo: sac_her
  seed: 104
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-scratch-s104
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
  - figure: fig3
    panel: FetchPush
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-gargaml-s105
  algo: sac_her
  seed: 105
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-from-mtl-s105
  algo: sac_her
  seed: 105
  task: FetchPush
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPush
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-Push-scratch-s105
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
  - figure: fig3
    panel: FetchPush
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 130
- name: finetune-PickAndPlace-from-gargaml-s101
  algo: sac_her
  seed: 101
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-mtl-s101
  algo: sac_her
  seed: 101
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s101
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-scratch-s101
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
  - figure: fig3
    panel: FetchPickAndPlace
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-gargaml-s102
  algo: sac_her
  seed: 102
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-mtl-s102
  algo: sac_her
  seed: 102
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s102
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-scratch-s102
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
  - figure: fig3
    panel: FetchPickAndPlace
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-gargaml-s103
  algo: sac_her
  seed: 103
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-mtl-s103
  algo: sac_her
  seed: 103
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s103
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-scratch-s103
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
  - figure: fig3
    panel: FetchPickAndPlace
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-gargaml-s104
  algo: sac_her
  seed: 104
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-mtl-s104
  algo: sac_her
  seed: 104
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s104
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-scratch-s104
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
  - figure: fig3
    panel: FetchPickAndPlace
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-gargaml-s105
  algo: sac_her
  seed: 105
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-from-mtl-s105
  algo: sac_her
  seed: 105
  task: FetchPickAndPlace
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s105
  epochs: null
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchPickAndPlace
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 200
- name: finetune-PickAndPlace-scratch-s105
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
  - figure: fig3
    panel: FetchPickAndPlace
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 200
