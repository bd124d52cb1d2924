# Ground truth with seeded pose noise (from giga-dummy-plugin).
_target_: giga_dummy_plugin.components.NoisyGroundTruthTracker
sigma_m: 0.01
sigma_deg: 0.1
every: 5
seed: 0
