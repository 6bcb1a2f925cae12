# The paper's six objects (grayBox, blueBox, cuboid, parallelogram, star, octagon) dropped
# into BlenderProc's BOP-challenge room. Paths are relative to this file. One of each box and
# 4-6 of each piece per scene: more pieces per render, and more hidden, than the paper's own set
# (its Table 3: about one of each class per image); `--set objects.2.instances=1` and so on give
# that (docs/training.md measures both).
seed: 1

objects:
  - name: grayBox
    mesh: ../assets/objects/gray_box.obj
    unit: mm
    recenter: false          # origin at the bottom centre of the box
    color: [0.42, 0.42, 0.42]
    instances: 1
  - name: blueBox
    mesh: ../assets/objects/blue_box.obj
    unit: mm
    color: [0.06, 0.18, 0.62]
    instances: 1
  - name: cuboid
    mesh: ../assets/objects/cuboid.obj
    unit: mm
    recenter: true
    color: [0.72, 0.08, 0.06]
    instances: {integers: [4, 6]}
  - name: parallelogram
    mesh: ../assets/objects/parallelogram.obj
    unit: mm
    recenter: true
    color: [0.08, 0.50, 0.14]
    instances: {integers: [4, 6]}
  - name: star
    mesh: ../assets/objects/star.obj
    unit: mm
    recenter: true
    color: [0.85, 0.68, 0.04]
    instances: {integers: [4, 6]}
  - name: octagon
    mesh: ../assets/objects/octagon.obj
    unit: mm
    recenter: true
    color: [0.88, 0.36, 0.04]
    instances: {integers: [4, 6]}

room:
  half_extent_m: 2.0
  wall_height_m: 4.0
  light_height_m: 10.0

drop:
  step_hz: 240
  solver_iterations: 20
  min_time_s: 0.5
  max_time_s: 10
  spawn_min: [-0.2, -0.2, 0.05]
  spawn_max: [0.2, 0.2, 0.6]
