# The paper's scale (section 3): 750 scenes x 25 cameras = 18,750 images at 640 x 480, path
# traced, and full training, for a bigger machine or a cluster (generation shards across
# processes: docs/cluster.md; `cad2skill pipeline --from train` picks up a dataset generated
# there). The demonstration is simulated at 1280 x 720 from the front. docs/pipeline.md.
pipeline:
  objects: paper.yaml
  hand: true
  hand_instances: 2
  generate:
    scenes: 750
    views: 25
    width: 640
    height: 480
    renderer: pathtrace
  train:
    epochs: 100
    imgsz: 640
    batch: 16
    model: n
    close_mosaic: 10
    weights: auto            # the shipped pretrained weights (assets/models/); none: random
  validate:
    conf: 0.01
  demo:
    config: demo_paper.yaml
    camera: front
    width: 1280
    height: 720
    seed: 1
  imitate:
    detections: model
    confidence: 0.25
    fixtures: [grayBox, blueBox]   # the boxes never move: never task objects
  plan:
    start: [0.3, -0.2, 0.3]
    shift: [0.05, 0.03, 0.0]
