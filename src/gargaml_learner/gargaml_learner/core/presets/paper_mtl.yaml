# Paper appendix D / section 4.3: SAC + HER MTL, one shared buffer, a task drawn uniformly per epoch.
algorithm: mtl
train_tasks: [FetchReach, FetchPush, FetchPickAndPlace]
eval_task: FetchSlide        # held-out test task of the second experiment (fine-tune it from this init)
train_goal_split: all
eval_goal_split: all
epochs: 200                  # appendix; section 5.2 says 50 (100 for FetchSlide)
cycles: 2
episodes_per_epoch: 50
gradient_updates: 20
max_episode_steps: 50
num_envs: 1
actor_lr: 0.001
critic_lr: 0.001
alpha_lr: 0.001
gamma: 0.98
tau: 0.001
buffer_size: 1000000
batch_size: 256
seed: 123
her: true
k_her: 4
