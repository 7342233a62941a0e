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
num_threads: 1             # torch intra-op threads; tiny per-seed ops are fastest on one
trace_plant: true          # replay the plant step as a TorchScript graph (same ops, less overhead)
fast: false                # the fast path: the whole loop as one generated C++ kernel (see fuse)
fuse: true                 # fast path: fuse the whole loop (CPU, paper components); false: torch.compile the plant only
