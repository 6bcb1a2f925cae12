seed: 1
objects:
  - {name: cuboid, mesh: cuboid.obj, unit: mm, instances: {integers: [4, 6]}}
room: {half_extent_m: 2}
