# The paper's demonstration (section 3): a person moves four pieces one by one from the blue
# box into the gray box while a fixed RGB-D camera records. `cad2skill simulate-demo` renders
# it with a proxy hand and writes a recording plus ground truth (docs/recording-format.md).
# Paths are relative to this file.
seed: 1

objects:
  - name: grayBox
    mesh: ../assets/objects/gray_box.obj
    unit: mm
    color: [0.42, 0.42, 0.42]
  - name: blueBox
    mesh: ../assets/objects/blue_box.obj
    unit: mm
    color: [0.06, 0.18, 0.62]
  - name: cuboid
    mesh: ../assets/objects/cuboid.obj
    unit: mm
    recenter: true
    color: [0.72, 0.08, 0.06]
  - name: parallelogram
    mesh: ../assets/objects/parallelogram.obj
    unit: mm
    recenter: true
    color: [0.08, 0.50, 0.14]
  - name: star
    mesh: ../assets/objects/star.obj
    unit: mm
    recenter: true
    color: [0.85, 0.68, 0.04]
  - name: octagon
    mesh: ../assets/objects/octagon.obj
    unit: mm
    recenter: true
    color: [0.88, 0.36, 0.04]

# The table is the room's floor.
room:
  half_extent_m: 1.5
  wall_height_m: 2.5
  light_height_m: 2.5

task:
  source_box: blueBox
  target_box: grayBox
  pieces: [cuboid, star, parallelogram, octagon]   # the order they are moved in
  source_position: [-0.16, 0.0]
  target_position: [0.16, 0.0]
  fps: 30
  lead_in_s: 1.0     # first and last second without the hand
  lead_out_s: 1.0

hand:
  home: [0.0, -0.55, 0.40]    # the person stands at -y
  speed_mps: {uniform: [0.30, 0.45]}
  pause_s: {uniform: [0.10, 0.50]}

camera:
  preset: front      # front, high, left, right, side (the paper used five positions), or custom
  width: 1280
  height: 720

sensor:
  depth_scale: 0.001
