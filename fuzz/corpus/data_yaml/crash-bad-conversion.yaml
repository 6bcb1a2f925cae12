names:
  7: a
  -1:h: {a: 1}
