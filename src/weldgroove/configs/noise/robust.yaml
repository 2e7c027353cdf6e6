# Merged over the `train` distribution (weldgroove simulate --distribution train --config
# src/weldgroove/configs/noise/robust.yaml): the noise model drawn per scene from the calibrated
# defaults up to and beyond the `heavy-reflection` preset's ghosts, secondary bounces, spikes,
# dropouts and exposure errors, so that the network sees strong reflections in training. The bead
# glow keeps train.yaml's 0-0.2 mm: a wider range biased P2-P4 on glow-free profiles.
reflection_ranges:
  ghost_gain: [1.0, 14.0]
  bounce_gain: [1.0, 6.0]
  mirror_min_specular: [0.08, 0.15]
  exposure_jitter: [0.3, 0.7]
  speckle_scale: [1.0, 3.5]
  bead_glow_mm: [0.0, 0.2]
  glint_bias_max: [0.1, 0.2]
  dropout_rate: [0.003, 0.025]
  dropout_run_rate: [0.2, 2.0]
  spike_rate: [0.003, 0.025]
