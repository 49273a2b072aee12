# SAC hyperparameters for the closed-loop environment (12 decisions, delays up to 0.25 s, +-20 % parameters,
# a fresh imperfection draw every episode): stable-baselines3's defaults for continuous control with a smaller
# network, one environment (one gradient step per decision), learning from the 20th episode on.
n_envs: 1
policy: MlpPolicy
learning_rate: 3.0e-4
buffer_size: 100000
learning_starts: 240
batch_size: 256
tau: 0.005
gamma: 0.99
train_freq: 1
gradient_steps: 1
ent_coef: auto
net_arch: [64, 64]
norm_reward: false   # the replay buffer keeps rewards; a running normalization would change them after the fact
log_std_init: -3.0   # stable-baselines3's SAC default (used only with gSDE)
eval_freq: 1200      # agents train: decisions between evaluations (100 episodes of 12 decisions)
eval_episodes: 8     # 8 draws, the same 8 at every evaluation (common random numbers)
checkpoint_freq: 1200
