objects:
  - {name: a, mesh: a.obj, instances: 1.5}
  - {name: a, mesh: [1, 2]}
objects: 3
