# A large pool of 1,000 generated household objects from the same generator as study63, in
# study63's material shares, for pretraining priors and the vamat-1k benchmark. Its own seed
# makes every shape, texture and relief differ from study63's (checked by the tests).
# Ids pool1k_000 .. pool1k_999.
name: pool1k
seed: 1000
texture_size: 128          # texture images, pixels per side
generated:
  prefix: pool1k
  size: 1000
  shares_of: study63
