# The whole chain on a 2-core machine in under half an hour (`cad2skill pipeline --config
# configs/pipeline_quick.yaml --out runs/quick`): a small dataset of the paper's six objects
# and the proxy hand at 320 x 240, a short training run, validation on the held-out split, a
# simulated demonstration from the front at 640 x 360, imitation with the trained detector, and
# the task planned for new object positions. Paths are relative to this file; docs/pipeline.md.
pipeline:
  objects: paper.yaml        # the CAD objects' config (units, class names, colours)
  hand: true                 # the proxy hand is a class (the demonstration's hand is still
                             # tracked from the RGB-D foreground: imitate.hand is auto)
  hand_instances: 1          # one per scene: two hide too many pieces (docs/pipeline.md); its
                             # skin drawn as the demonstration's, a sleeve piece beside it
  generate:
    scenes: 240
    views: 5                 # 1,200 images: 960 train, 240 val; more scenes with fewer views
                             # each beat 48 x 25 at the same images (docs/pipeline.md)
    width: 320
    height: 240
    renderer: raster         # the EGL rasterizer; pathtrace is the reference and much slower
  train:
    epochs: 40
    val_period: 10           # validate epochs 10, 20, 30 and 40: ~7 s each saved for epochs
    imgsz: 320
    batch: 16
    nbs: 16                  # an optimizer step each batch: 4x Ultralytics' (64) steps, +0.04
                             # mAP50-95 in a run this short (docs/training.md)
    model: n
    close_mosaic: 10         # the last epochs without mosaic
    weights: auto            # the shipped pretrained weights (assets/models/); none: random
  validate:
    conf: 0.01               # Ultralytics' validation threshold
  demo:
    config: demo_paper.yaml
    camera: front
    width: 640
    height: 360
    seed: 1
  imitate:
    detections: model        # the trained detector finds the objects
    hand: auto               # the hand from the RGB-D foreground, no model
    confidence: 0.1          # a short training run: keep the weaker detections
    fixtures: [grayBox, blueBox]   # the boxes never move: never task objects
  plan:
    start: [0.3, -0.2, 0.3]  # the end effector's start, robot frame (metres)
    shift: [0.05, 0.03, 0.0] # each piece's new position: where it was picked plus this
