# fusion: one MaterialDecision per ended episode.
fusion:
  ros__parameters:
    fusion_checkpoint: ""              # runs/train/<run>/fusion/checkpoint.pt; empty: mean probability
    grace_s: 5.0                       # s to wait after END for trailing votes
    modalities: [vision, touch, audio]
