# Merged over the `train` distribution (weldgroove simulate --distribution train --config matte):
# grooves that do not mirror the laser (sand-blasted, painted or dull steel, or a scanner that
# rejects secondary peaks): no inter-reflection ghosts, no secondary bounces, and speckle from none
# to 1.25 times the calibrated default. The calibrated default puts a mirror ghost on the bevel of nearly
# every profile; a network trained on that alone learns the ghost as a cue and, on ghost-free
# profiles, puts P1 and P2 a millimetre off (docs/model.md, "Stage 6").
reflection:
  ghosts: false
  bounces: false
reflection_ranges:
  speckle_scale: [0.0, 2.5]
  exposure_jitter: [0.0, 0.3]
  dropout_rate: [0.0, 0.003]
  spike_rate: [0.0, 0.003]
