# Category mapping of habitat_simple_room.glb, keyed by glTF node name (node names are tried before
# mesh and material names; all its meshes share one material called "Material").
#   Cube          the floor slab (10.5 x 10.8 m, 0.2 m thick)
#   Cube.001      a 2 m box standing on the floor
#   Cube.002      the table top (1.4 x 1.4 m at 1.13 m)
#   Cube.003-006  the table's four legs
names:
  Cube: floor
  Cube.001: objects
  Cube.002: table
  Cube.003: table
  Cube.004: table
  Cube.005: table
  Cube.006: table
