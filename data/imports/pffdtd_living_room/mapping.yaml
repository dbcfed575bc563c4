# Category mapping of pffdtd_living_room.obj (one usemtl group per material; names match
# case-insensitively).  Categories are Matterport3D mpcat40 names (anavi/semantics/categories.py).
names:
  Walls: wall
  Floor: floor
  Ceiling: ceiling
  Window: window
  Door: door
  Couch: sofa
  Book_Shelf: shelving
  Kallax: shelving
  Desk: table
  Table: table
  Coffee_Table: table
  TV_42: tv_monitor
  TV_55: tv_monitor
  TV_Table: cabinet
  Monitors: tv_monitor
  Speakers: objects
  Speaker_Stands: furniture
