"""Per-vertex tangent frames (MikkTSpace, Lengyel) and the mesh helpers they need."""
