# Settings of the open-loop searches of the learning benchmark (agents/learning.py), over the closed-loop
# environment's 12 x 2 actions. Every candidate of a CMA-ES generation, and every random candidate, is scored on
# `episodes` shared imperfection draws (common random numbers); `objective` is mean or cvar (worst 20 %).
cmaes:
  episodes: 1      # new draws every generation: the search averages the noise over generations
  sigma0: 0.5      # initial step size, action units
  objective: mean
random:
  episodes: 4      # the same 4 draws for every candidate, so the best is not picked by a lucky draw alone
  objective: mean
