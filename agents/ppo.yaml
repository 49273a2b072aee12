# PPO hyperparameters for StepwiseDeployment-v0 (stable-baselines3). Episodes are three decisions long, so
# rollouts are short and gamma is high: every decision matters for the episode's worst peak.
n_envs: 2
vec_env: batched     # or threaded (agents/vec_env.py): the same rollouts, bit for bit
policy: MlpPolicy
n_steps: 96          # per environment and update: 32 episodes per env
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
log_std_init: -0.5
eval_freq: 480       # timesteps (summed over envs) between evaluations
eval_episodes: 1     # on the same imperfection draw at every evaluation (best/ is chosen on common draws)
checkpoint_freq: 480
