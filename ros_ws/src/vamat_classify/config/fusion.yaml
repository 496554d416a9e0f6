# fusion: one MaterialDecision per ended episode.
fusion:
  ros__parameters:
    fusion_checkpoint: ""              # models/<run>/fusion/checkpoint.pt; empty: mean probability
    grace_s: 20.0                      # s to wait after END for trailing votes (a cold model may be slow)
    modalities: [vision, touch, audio]
