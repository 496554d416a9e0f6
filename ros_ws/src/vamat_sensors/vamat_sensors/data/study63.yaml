# The study's object set: 63 generated household objects with the material counts of the
# paper's Table 1 (ceramic 14, plastic 13, polycarbonate 10, steel 10, wood 10, iron 6).
# Ids study63_000 .. study63_062 are stable for a given seed and generator version.
name: study63
seed: 63
texture_size: 128          # texture images, pixels per side
generated:
  prefix: study63
  counts:
    ceramic: 14
    plastic: 13
    polycarbonate: 10
    steel: 10
    wood: 10
    iron: 6
