# Merged over the `train` distribution (weldgroove simulate --distribution train --config wide):
# scanner poses well beyond the default jitter (standoff ±20 mm, tilt ±5°, roll ±8°, yaw ±3°,
# lateral ±5 mm), as a robot meets them: a tracking error or a mounting offset that puts the
# groove up to 16 mm off the centre of the field of view, and the torch's work angle rolling the
# scanner round the seam. Networks trained on the default poses alone were 1.0 mm off in the inner
# corners with a lateral offset of up to ±12 mm and 0.6 mm with a roll of up to ±20°
# (docs/model.md, "Stage 7").
jitter: {standoff: 30.0, tilt: 10.0, roll: 20.0, yaw: 6.0, lateral: 16.0}
