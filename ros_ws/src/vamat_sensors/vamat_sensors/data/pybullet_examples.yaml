# Real meshes shipped with pybullet_data, as an example of external objects in a manifest.
# Their appearance and physics are drawn from the material distributions (seeded below).
name: pybullet_examples
seed: 11
objects:
  - id: pybullet_mug
    name: red mug
    category: mug
    material: ceramic
    mesh: package://pybullet_data/objects/mug.urdf   # its visual mesh has a hole in the handle: filled
    scale: 1.0                                       # already in metres (8 x 12 x 10 cm)
  - id: pybullet_duck
    name: bath duck
    category: toy
    material: plastic
    mesh: package://pybullet_data/duck.obj
    scale: 0.06                                      # the file is ~1.65 units long: a 10 cm duck
    rotate_deg: [90, 0, 0]                           # the file is y-up
  - id: pybullet_bunny
    name: bunny figurine
    category: figurine
    material: ceramic
    mesh: package://pybullet_data/bunny.obj
    scale: 0.06                                      # ~2 units long: a 12 cm figurine
    rotate_deg: [90, 0, 0]                           # the file is y-up
