# Domain randomisation and perturbation spec used by `rhex-gym train` and `rhex-gym benchmark`.
# Every key is an RHexSLIP-v0 kwarg (rhex_gym/envs/rhex_slip.py). A pair [lo, hi] is drawn uniformly
# per episode; lo_rule is a weight mix of liftoff rules drawn per episode.
#
# Conditions built from it:
#   nominal       : the paper's plant, no perturbations
#   perturbed     : + `perturbations`
#   perturbed_dr  : + `perturbations` + `randomisation`
#   strong        : + `strong_perturbations` + `randomisation` (the "makes open-loop gaits fall" case)
#   rough         : the paper's plant on rough ground: `rough` (random_steps drawn per episode)
perturbations:
  perturbation_probability: 0.1    # chance per stride of a touchdown kick
  perturbation_speed: 0.4          # m/s, uniform in [-0.4, 0.4] (the paper's Sec. 3 size)
  perturbation_heading: 0.4        # rad
  perturbation_phase: 0.04         # s
strong_perturbations:
  perturbation_probability: 0.1
  perturbation_speed: 0.8
  perturbation_heading: 0.8
  perturbation_phase: 0.08
randomisation:
  c: [10.0, 25.0]                  # leg damping, N s/m (paper 17.5)
  k: [1200.0, 1800.0]              # leg stiffness, N/m (paper 1500)
  mass: [6.3, 7.7]                 # body mass, kg (paper 7.0, +-10%)
  supply_voltage: [22.0, 26.0]     # V_s, V (paper 25)
  lo_rule: {vertical_force: 0.7, leg_force: 0.3}   # liftoff-rule mix
  clock_jitter: [0.0, 0.02]        # relative std of t_c per stride
rough:
  terrain_height_std: [0.005, 0.015]   # m, std of the tread heights (clamped to +-3 std), per episode
  terrain_patch_length: [0.15, 0.4]    # m, mean tread length (treads uniform in [0.5, 1.5] of it)
