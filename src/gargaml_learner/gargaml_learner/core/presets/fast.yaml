# Learns FetchReach in a few minutes on 2 CPU cores (not a paper setting).
algorithm: sac_her
task: FetchReach
train_goal_split: train
eval_goal_split: test
epochs: 10
cycles: 2
episodes_per_epoch: 16
gradient_updates: 100
num_envs: 4
eval_episodes: 20
tau: 0.05
init_alpha: 0.1
alpha_lr: 0.001
buffer_size: 200000
batch_size: 256
seed: 123
