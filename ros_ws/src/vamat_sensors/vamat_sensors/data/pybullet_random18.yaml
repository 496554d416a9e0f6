# 18 of pybullet_data's 1,000 random objects (random_urdfs: convex decompositions of meshes nobody
# here made), 3 per material: an external set to check that external meshes load, sample and sense.
name: pybullet_random18
seed: 22
objects:
  - mesh: package://pybullet_data/random_urdfs/000/000.urdf
    material: ceramic
    id: random_000
  - mesh: package://pybullet_data/random_urdfs/001/001.urdf
    material: iron
    id: random_001
  - mesh: package://pybullet_data/random_urdfs/002/002.urdf
    material: plastic
    id: random_002
  - mesh: package://pybullet_data/random_urdfs/003/003.urdf
    material: polycarbonate
    id: random_003
  - mesh: package://pybullet_data/random_urdfs/004/004.urdf
    material: steel
    id: random_004
  - mesh: package://pybullet_data/random_urdfs/005/005.urdf
    material: wood
    id: random_005
  - mesh: package://pybullet_data/random_urdfs/006/006.urdf
    material: ceramic
    id: random_006
  - mesh: package://pybullet_data/random_urdfs/007/007.urdf
    material: iron
    id: random_007
  - mesh: package://pybullet_data/random_urdfs/008/008.urdf
    material: plastic
    id: random_008
  - mesh: package://pybullet_data/random_urdfs/009/009.urdf
    material: polycarbonate
    id: random_009
  - mesh: package://pybullet_data/random_urdfs/010/010.urdf
    material: steel
    id: random_010
  - mesh: package://pybullet_data/random_urdfs/011/011.urdf
    material: wood
    id: random_011
  - mesh: package://pybullet_data/random_urdfs/012/012.urdf
    material: ceramic
    id: random_012
  - mesh: package://pybullet_data/random_urdfs/013/013.urdf
    material: iron
    id: random_013
  - mesh: package://pybullet_data/random_urdfs/014/014.urdf
    material: plastic
    id: random_014
  - mesh: package://pybullet_data/random_urdfs/015/015.urdf
    material: polycarbonate
    id: random_015
  - mesh: package://pybullet_data/random_urdfs/016/016.urdf
    material: steel
    id: random_016
  - mesh: package://pybullet_data/random_urdfs/017/017.urdf
    material: wood
    id: random_017
