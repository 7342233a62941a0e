# The loop's timing and execution path: SimulationSettings' defaults (--cfg job prints them; sim.dt=5e-4 sets one).
#   dt                   control period in s (zero-order hold)
#   duration             simulated seconds
#   substeps             plant steps per control sample (RK4 with substeps steps)
#   plant_dt             the plant step instead of substeps (takes precedence); sim.dt must be a whole multiple
#   integrator           rk4 | semi_implicit_euler
#   divergence_velocity  rad/s: a seed past it (or not finite) is marked diverged and frozen
#   num_seeds            seeds batched in one tensor program
#   dtype                float64 | float32
#   device               cpu | cuda
#   num_threads          CPU threads of the loop: auto = what the batch can use; or a number
#   plant_kernel         eager loop: the plant's control period as one kernel generated from its code (false: op by op)
#   backend              auto: the whole loop as one generated C++ kernel when it builds, else the eager loop
#                        (with a notice why); fused: insist (an error when it cannot); compiled: the plant alone
#                        compiled by torch.compile (the rest eager); eager: every component op by op
#   unroll_limit         fused kernel: tensors of more elements per seed (a network's weights) run as loops,
#                        smaller ones element by element (faster to run, slower to build)
defaults:
  - sim_schema
  - _self_
