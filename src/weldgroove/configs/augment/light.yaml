# Lighter augmentation for training on the calibrated simulator (ghost_gain 4, reflection_ranges):
# the simulated profiles already carry realistic reflections, so the synthetic noise transforms
# are drawn about half as often as in the default "extensive regime" (AugmentConfig).
# Use: weldgroove train ... --augment-config src/weldgroove/configs/augment/light.yaml
p_affine: 0.6
p_noise: 0.2
p_gaps: 0.2
p_dropout: 0.15
p_ghosts: 0.15
p_spikes: 0.15
p_cut: 0.15
