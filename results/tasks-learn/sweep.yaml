experiment: tasks
name: tasks-learn
options:
  command: gargaml experiment tasks --finetune-tasks FetchReach --pretrain-epochs
    mtl=30 gargaml=5 --finetune-epochs 8 --in-process --name tasks-learn --commit
  in_process: true
  bags: false
  jobs: 2
  updated: '2026-12-15T06:26:12Z'
runs:
- name: pretrain-gargaml-s1
  algo: gargaml
  seed: 1
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 5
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
  planned_epochs: 5
- name: pretrain-mtl-s1
  algo: mtl
  seed: 1
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 30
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
  planned_epochs: 30
- name: pretrain-gargaml-s2
  algo: gargaml
  seed: 2
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 5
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
  planned_epochs: 5
- name: pretrain-mtl-s2
  algo: mtl
  seed: 2
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 30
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
  planned_epochs: 30
- name: pretrain-gargaml-s3
  algo: gargaml
  seed: 3
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 5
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
  planned_epochs: 5
- name: pretrain-mtl-s3
  algo: mtl
  seed: 3
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 30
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
  planned_epochs: 30
- name: pretrain-gargaml-s4
  algo: gargaml
  seed: 4
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 5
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
  planned_epochs: 5
- name: pretrain-mtl-s4
  algo: mtl
  seed: 4
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 30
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
  planned_epochs: 30
- name: pretrain-gargaml-s5
  algo: gargaml
  seed: 5
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 5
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
  planned_epochs: 5
- name: pretrain-mtl-s5
  algo: mtl
  seed: 5
  task: null
  tasks:
  - FetchReach
  - FetchPush
  - FetchPickAndPlace
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 30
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
  planned_epochs: 30
- name: finetune-Slide-from-gargaml-s1
  algo: sac_her
  seed: 1
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s1
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-mtl-s1
  algo: sac_her
  seed: 1
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s1
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-scratch-s1
  algo: sac_her
  seed: 1
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-gargaml-s2
  algo: sac_her
  seed: 2
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s2
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-mtl-s2
  algo: sac_her
  seed: 2
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s2
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-scratch-s2
  algo: sac_her
  seed: 2
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-gargaml-s3
  algo: sac_her
  seed: 3
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s3
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-mtl-s3
  algo: sac_her
  seed: 3
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s3
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-scratch-s3
  algo: sac_her
  seed: 3
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-gargaml-s4
  algo: sac_her
  seed: 4
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s4
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-mtl-s4
  algo: sac_her
  seed: 4
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s4
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-scratch-s4
  algo: sac_her
  seed: 4
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-gargaml-s5
  algo: sac_her
  seed: 5
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s5
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-from-mtl-s5
  algo: sac_her
  seed: 5
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s5
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Slide-scratch-s5
  algo: sac_her
  seed: 5
  task: FetchSlide
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchSlide
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-gargaml-s1
  algo: sac_her
  seed: 1
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s1
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-mtl-s1
  algo: sac_her
  seed: 1
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s1
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-scratch-s1
  algo: sac_her
  seed: 1
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-gargaml-s2
  algo: sac_her
  seed: 2
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s2
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-mtl-s2
  algo: sac_her
  seed: 2
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s2
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-scratch-s2
  algo: sac_her
  seed: 2
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-gargaml-s3
  algo: sac_her
  seed: 3
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s3
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-mtl-s3
  algo: sac_her
  seed: 3
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s3
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-scratch-s3
  algo: sac_her
  seed: 3
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-gargaml-s4
  algo: sac_her
  seed: 4
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s4
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-mtl-s4
  algo: sac_her
  seed: 4
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s4
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-scratch-s4
  algo: sac_her
  seed: 4
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-gargaml-s5
  algo: sac_her
  seed: 5
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-gargaml-s5
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: gargaml
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-from-mtl-s5
  algo: sac_her
  seed: 5
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: pretrain-mtl-s5
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: mtl
    column: test_success
  role: finetune
  planned_epochs: 8
- name: finetune-Reach-scratch-s5
  algo: sac_her
  seed: 5
  task: FetchReach
  tasks: null
  eval_task: null
  train_split: train
  eval_split: test
  init_from: null
  epochs: 8
  preset: budget
  sets: []
  curves:
  - figure: fig3
    panel: FetchReach
    method: scratch
    column: test_success
  role: finetune
  planned_epochs: 8
