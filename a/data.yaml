# Ultralytics YOLO-OBB dataset written by cad2skill. Paths are relative to this file.
train: images/train
val: images/val
nc: 6
names:
  0: grayBox
  1: blueBox
  2: cuboid
  3: parallelogram
  4: star
  5: octagon
