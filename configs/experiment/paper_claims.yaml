# @package _global_
# The paper's claims on three plants, on 32 seeds (1000-1031) other than the stability map's (0-31, where Ks = 20
# was picked as neuro-SMC's best): SMC and neuro-SMC at Ks = 10, 20, 50 and 100 (the paper's) in one batch per
# job, on the nominal arm, with model error (each seed its own arm) and on the real arm (limits, delay,
# encoders, noise, a load step, starting offsets):
#   python experiments/run.py --multirun experiment=paper_claims
# - neuro-SMC beats SMC at the same gains (Tables 1-2): compare_<plant>_nsmc_ks100_vs_smc_ks100.md;
# - lower gains lose SMC the track, not neuro-SMC (Section 6.2): summary.md's on-track fractions;
# - the network relieves Ks, with less chattering: compare_<plant>_nsmc_ks20_vs_smc_ks100.md (errors and each
#   joint's chattering, of the applied torque too on the real arm; Holm-adjusted p-values).
seed: 1000
grid:
  controller.Ks: [10, 20, 50, 100]
sim:
  num_seeds: 32
figures: false
comparisons:
  - {name: nominal_nsmc_ks20_vs_smc_ks100, a: "controller=smc,plant=nominal,controller.Ks=100",
     b: "controller=nsmc,plant=nominal,controller.Ks=20", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 20"]}
  - {name: nominal_nsmc_ks100_vs_smc_ks100, a: "controller=smc,plant=nominal,controller.Ks=100",
     b: "controller=nsmc,plant=nominal,controller.Ks=100", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 100"]}
  - {name: model_error_nsmc_ks20_vs_smc_ks100, a: "controller=smc,plant=model_error,controller.Ks=100",
     b: "controller=nsmc,plant=model_error,controller.Ks=20", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 20"]}
  - {name: model_error_nsmc_ks100_vs_smc_ks100, a: "controller=smc,plant=model_error,controller.Ks=100",
     b: "controller=nsmc,plant=model_error,controller.Ks=100", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 100"]}
  - {name: real_arm_nsmc_ks20_vs_smc_ks100, a: "controller=smc,plant=real_arm,controller.Ks=100",
     b: "controller=nsmc,plant=real_arm,controller.Ks=20", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 20"]}
  - {name: real_arm_nsmc_ks100_vs_smc_ks100, a: "controller=smc,plant=real_arm,controller.Ks=100",
     b: "controller=nsmc,plant=real_arm,controller.Ks=100", names: ["SMC, Ks = 100", "neuro-SMC, Ks = 100"]}
hydra:
  sweeper:
    params:
      controller: smc,nsmc
      plant: nominal,model_error,real_arm
