objects: [{name: "x\ny: 1", mesh: "a.obj", color: [1e300, -1, nan]}]
room: {half_extent_m: .inf}
