# Paper appendix B: SAC + GCPs + HER on one task.
# Epochs: appendix says 200; section 5.2 says 50 (100 for FetchSlide) per experiment.
# Cycles: section 5.2 says "2 cycles of 50 episodes"; appendix says at most 50 episodes per epoch:
# we use 50 episodes per epoch split over 2 cycles.
algorithm: sac_her
task: FetchReach
train_goal_split: train      # first experiment: train on zones A, B, C ...
eval_goal_split: test        # ... evaluate on zone D
epochs: 200
cycles: 2
episodes_per_epoch: 50
gradient_updates: 40
max_episode_steps: 50
num_envs: 1
actor_lr: 0.001
critic_lr: 0.001
alpha_lr: 0.001
gamma: 0.98
tau: 0.001                   # the paper calls it "soft target update parameter alpha"
buffer_size: 1000000
batch_size: 256
seed: 123
her: true
k_her: 4
