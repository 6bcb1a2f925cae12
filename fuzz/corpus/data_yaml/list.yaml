names: [a, b, c]
val: [x, y]
