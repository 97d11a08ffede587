# Learn the Fetch tasks on 2 CPU cores (not a paper setting; see docs/LEARNER.md "budget").
#   gargaml train --algo sac_her --task FetchPush --preset budget --seed 1
#   gargaml train --algo gargaml --task FetchPush --preset budget --seed 1       (experiment 1)
#   gargaml train --algo mtl --tasks FetchReach FetchPush FetchPickAndPlace --preset budget
# Levers over paper_sac_her, each measured in docs/LEARNER.md: -1/0 rewards (an optimistic
# zero-initialised critic), 3-step returns, 30% uniform random actions while training,
# tau 0.05, initial temperature 0.1, 4 envs per cycle, batches of 512 (bf16 where the CPU has native
# bf16 matmuls) through the compiled hand-derived update (sac_update: compiled, 1.7x the autograd update
# at this batch on an AMX CPU).
# per_algorithm, then per_task (or `multitask` for several train tasks) override the top level;
# --set and the command-line flags override everything.
algorithm: sac_her
task: FetchPush
train_goal_split: train        # experiment 1 protocol: train on zones A, B, C ...
eval_goal_split: test          # ... evaluate on zone D
reward_type: negative
gamma: 0.98
tau: 0.05
init_alpha: 0.1
n_step: 3
random_eps: 0.3
num_envs: 4
cycles: 10
episodes_per_epoch: 40         # 4 per cycle = 200 env steps, then gradient_updates updates
gradient_updates: 50
batch_size: 512
precision: auto                # bf16 batches where the CPU has native bf16 matmuls (AMX, AVX512-BF16); float32 elsewhere
sac_update: compiled
eval_episodes: 20
buffer_size: 1000000
epochs: 100
per_algorithm:
  gargaml:                     # the critics' meta-step matches SAC+HER's critic step (docs/LEARNER.md "GARGAML schedule")
    inner_updates: 1           # one plain SGD inner step (paper's inner lr 0.001), each clipped to norm 10
    inner_grad_clip: 10.0
    meta_iterations: 100       # a cycle collects twice SAC+HER's env steps (post-adaptation episodes):
    meta_batch_size: 512       #   twice its updates keeps 0.25 critic and actor steps per env step
    meta_lr: 0.001             # Adam at SAC's critic lr and batch
    meta_batch_source: task_and_meta   # the critics' only gradient sees R_i and R_meta_i, half each
per_task:
  FetchReach:                  # the `fast` schedule (rewards and returns as the other tasks, so
    epochs: 10                 # that fine-tuning from a multitask init keeps the critic's scale)
    cycles: 2
    episodes_per_epoch: 16
    gradient_updates: 100
    batch_size: 256
    precision: float32
    sac_update: autograd       # 10 epochs: not worth the ~20 s of compilation of a first run
    per_algorithm:
      gargaml:                 # 4 pre- and 4 post-adaptation episodes a cycle: SAC+HER's 800 env steps and
        episodes_per_epoch: 8  # 200 updates an epoch (with 8 pre-adaptation ones it collected 1.5x)
  FetchPush:
    epochs: 130                # 260k env steps
    per_algorithm:
      gargaml:                 # post-adaptation episodes double an epoch's env steps: the same 260k
        epochs: 65
  FetchPickAndPlace:
    epochs: 200                # 400k env steps
    per_algorithm:
      gargaml:                 # post-adaptation episodes double an epoch's env steps: the same 400k
        epochs: 100
    scripted_envs: 1           # 1 of the 4 training episodes a cycle from the scripted controller: the block
                               # must be lifted before HER has any goal in the air to relabel. The same share
                               # for every algorithm (GARGAML: of its pre-adaptation R_i episodes; its
                               # post-adaptation episodes stay the adapted policy's own)
  FetchSlide:
    epochs: 250                # 500k env steps (seed 1: 0.42 on 100 fresh zone-D episodes; 800k gave 0.41)
    per_algorithm:
      gargaml:                 # the same 500k
        epochs: 125
  multitask:                   # mtl / gargaml on Reach + Push + PickAndPlace: 600k env steps (3 Push budgets of 200k, 2.3 of 260k)
    epochs: 300                # mtl: one task per epoch, 2k env steps an epoch
    per_algorithm:
      gargaml:                 # every task each cycle, plus post-adaptation episodes: 12k env steps an epoch
        epochs: 50
    eval_tasks: [FetchReach, FetchPush, FetchPickAndPlace]   # each train task's zone-D success per epoch
