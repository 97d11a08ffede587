# Paper appendix C / Algorithm 1 / section 4.4: GARGAML.
algorithm: gargaml
train_tasks: [FetchReach, FetchPush, FetchPickAndPlace]
eval_task: FetchSlide
train_goal_split: all
eval_goal_split: all
epochs: 200                  # appendix; section 5.2 says 50 (100 for FetchSlide)
cycles: 2
episodes_per_epoch: 50
max_episode_steps: 50
num_envs: 1
inner_updates: 10
meta_iterations: 1           # Algorithm 1: one inner adaptation + meta-update per cycle
actor_lr: 0.001
critic_lr: 0.001
alpha_lr: 0.001
inner_actor_lr: 0.001
inner_critic_lr: 0.001
meta_lr: 0.005               # appendix lists an actor meta lr too; the actor gets no meta-step (appendix F)
meta_batch_size: 128
second_order: false
gamma: 0.98
tau: 0.001
buffer_size: 1000000
batch_size: 256
seed: 123
her: true
k_her: 4
