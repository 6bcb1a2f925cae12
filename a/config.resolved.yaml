seed: 1
objects:
  - name: grayBox
    mesh: ../assets/objects/gray_box.obj
    unit: mm
    recenter: false
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.42, 0.42, 0.42]
    instances: 1
    collision: auto
  - name: blueBox
    mesh: ../assets/objects/blue_box.obj
    unit: mm
    recenter: false
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.06, 0.18, 0.62]
    instances: 1
    collision: auto
  - name: cuboid
    mesh: ../assets/objects/cuboid.obj
    unit: mm
    recenter: true
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.72, 0.08, 0.06]
    instances: {integers: [4, 6]}
    collision: auto
  - name: parallelogram
    mesh: ../assets/objects/parallelogram.obj
    unit: mm
    recenter: true
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.08, 0.5, 0.14]
    instances: {integers: [4, 6]}
    collision: auto
  - name: star
    mesh: ../assets/objects/star.obj
    unit: mm
    recenter: true
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.85, 0.68, 0.04]
    instances: {integers: [4, 6]}
    collision: auto
  - name: octagon
    mesh: ../assets/objects/octagon.obj
    unit: mm
    recenter: true
    cad_linear_deflection_m: 0.0001
    cad_angular_deflection_rad: 0.2
    color: [0.88, 0.36, 0.04]
    instances: {integers: [4, 6]}
    collision: auto
room:
  half_extent_m: 2
  wall_height_m: 4
  light_height_m: 10
drop:
  step_hz: 480
  solver_iterations: 20
  min_time_s: 3
  max_time_s: 4
  check_interval_s: 1
  rest_position_m: 0.002
  rest_rotation_rad: 0.02
  mass_kg: 1
  friction: 1
  linear_damping: 0.99
  angular_damping: 0.99
  margin_m: 0.001
  sleep_linear_mps: 0.01
  sleep_angular_radps: 0.05
  spawn_min: [-0.2, -0.2, 0.05]
  spawn_max: [0.2, 0.2, 0.6]
  max_spawn_tries: 100
  max_hull_vertices: 40
  concavity_threshold: 0.8
render:
  renderer: pathtrace
  views: 25
  spp: 16
  max_bounces: 3
  light_selection: false
  denoise: true
  image_format: jpg
  jpeg_quality: 95
  threads: 0
  depth_scale_m: 0.0001
  amodal_masks: true
  aovs: false
  raster_shadows: true
  raster_ambient: 0.15
  denoiser:
    levels: 4
    sigma_luminance: 1.5
    sigma_normal: 64
    sigma_depth: 0.019999999552965164
    sigma_albedo: 0.10000000149011612
lights:
  ceiling_strength: {uniform: [3, 6]}
  ceiling_color: {uniform: [0.5, 1]}
  ceiling_half_extent_m: 3
  point_power_w: 200
  point_radius_m: 0.25
  point_color: {uniform: [0.5, 1]}
  point_distance_m: {uniform: [1, 1.5]}
  point_elevation_deg: {uniform: [5, 89]}
  background: 0.02
materials:
  textures_dir: ""
  families: [noise, wood, tiles, plaster, concrete, fabric, checker]
  texture_probability: 1
  texture_scale_m: {uniform: [0.3, 1.5]}
  object_roughness: {uniform: [0, 1]}
  object_specular: {uniform: [0, 1]}
  object_metallic: 0
  color_jitter: 0.05
camera:
  width: 640
  height: 480
  fx: 572.4114
  fy: 573.5704
  cx: 325.2611
  cy: 242.049
  intrinsics_json: ""
  radius_m: {uniform: [0.5, 1.1]}
  elevation_deg: {uniform: [5, 89]}
  inplane_rot_deg: {uniform: [-45, 45]}
  min_distance_m: 0.3
  min_visible_instances: 1
  min_visible_pixels: 100
  max_tries: 300
  poi_instances: 10
dataset:
  obb_source: visible
  min_visible_fraction: 0.1
  min_visible_pixels: 30
  val_fraction: 0.2
  dota: false
