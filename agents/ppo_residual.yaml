# PPO hyperparameters for the residual closed-loop policy (agents train --residual-on): as ppo_closed_loop.yaml
# with a narrower initial exploration. 12 decisions per episode, delays up to 0.25 s, +-20 %
# parameter randomization and a fresh imperfection draw every episode. Four environments on threads (two per
# core balance episodes of unequal length); rollouts of 96 decisions per environment (32 episodes per update).
n_envs: 4
policy: MlpPolicy
n_steps: 96
batch_size: 64
n_epochs: 10
learning_rate: 3.0e-4
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
net_arch: [64, 64]
log_std_init: -1.0   # exploration std 0.37 x the residual scale: small steps around a sharp optimum
eval_freq: 1536      # decisions (summed over envs) between evaluations
eval_episodes: 8     # 8 draws, the same 8 at every evaluation (common random numbers)
checkpoint_freq: 1536
