# audio_classifier: votes on every cell/samples/audio sample.
audio_classifier:
  ros__parameters:
    checkpoint: ""      # required: models/<run>/audio/checkpoint.pt from scripts/train.py
    device: cpu         # torch device, e.g. cpu or cuda
