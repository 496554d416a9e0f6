# touch_classifier: votes on every cell/samples/touch sample.
touch_classifier:
  ros__parameters:
    checkpoint: ""      # required: models/<run>/touch/checkpoint.pt from scripts/train.py
    device: cpu         # torch device, e.g. cpu or cuda
