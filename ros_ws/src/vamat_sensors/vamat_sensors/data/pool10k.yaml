# A large pool of 10,000 generated household objects from the same generator as study63, in
# study63's material shares: a pool that outgrows one machine (sharded collection). Its own seed
# makes every shape, texture and relief differ from study63's (checked by the tests).
# Ids pool10k_0000 .. pool10k_9999.
name: pool10k
seed: 10000
texture_size: 128          # texture images, pixels per side
generated:
  prefix: pool10k
  size: 10000
  shares_of: study63
