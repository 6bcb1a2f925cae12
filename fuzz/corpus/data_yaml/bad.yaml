names:
  7: a
  -1: b
path: {a: 1}
