# vision_classifier: votes on every cell/samples/vision sample.
vision_classifier:
  ros__parameters:
    checkpoint: ""      # required: models/<run>/vision/checkpoint.pt from scripts/train.py
    device: cpu         # torch device, e.g. cpu or cuda
