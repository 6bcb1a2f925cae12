# Everything but the objects for the pretraining set (bench/pretrain.sh): the BOP-challenge room
# of configs/paper.yaml, with the parts' colours and materials drawn widely per instance, so that
# the pretrained detector learns shapes, not one colour per class. bench/pretrain.sh appends this
# to the `objects:` section that `make_shapes` writes for the procedural parts.
seed: 1

room:
  half_extent_m: 2.0
  wall_height_m: 4.0
  light_height_m: 10.0

drop:
  step_hz: 480
  solver_iterations: 20
  min_time_s: 3
  max_time_s: 5               # hull collisions settle well within this
  # The rest test the shipped weights' scenes were made with: poses 1 s apart within 2 mm and
  # 0.02 rad, Bullet's own deactivation (docs/physics-drop.md).
  rest_window_s: 1
  rest_samples: 1
  rest_position_m: 0.002
  rest_rotation_rad: 0.02
  sleep_at_rest: false
  spawn_min: [-0.2, -0.2, 0.05]
  spawn_max: [0.2, 0.2, 0.6]

materials:
  color_jitter: 0.8            # each channel of the class colour times 1 + U(-0.8, 0.8)
  object_metallic: {uniform: [0, 0.6]}
