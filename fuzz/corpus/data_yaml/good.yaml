path: .
train: images/train
val: images/val
names:
  0: cuboid
  1: "M3: screw"
