defaults:
  - sim_schema
  - _self_

dt: 0.001                  # control period (zero-order hold)
duration: 10.0             # simulated seconds
substeps: 2                # plant steps per control sample (RK4 with 2 substeps)
plant_dt: null             # the plant step instead of substeps (takes precedence); sim.dt must be a whole multiple
integrator: rk4            # rk4 | semi_implicit_euler
divergence_velocity: 1000.0
num_seeds: 32              # seeds batched in one tensor program
dtype: float64             # float64 | float32
device: cpu                # cpu | cuda
num_threads: auto          # CPU threads of the loop: auto = what the batch can use; or a number
trace_plant: true          # eager loop: replay the plant step as a TorchScript graph (same ops, less overhead)
fast: auto                 # auto: the whole loop as one generated C++ kernel when it builds, else the eager loop
                           #   (with a notice why); true: insist (an error when it cannot); false: the eager loop
fuse: true                 # with fast=true, false compiles the plant alone with torch.compile (the rest eager)
unroll_limit: 64           # fused kernel: tensors of more elements per seed (a network's weights) run as loops,
                           #   smaller ones element by element (faster to run, slower to build)
