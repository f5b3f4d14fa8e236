"""Making meshes: grids and primitives, the built-in polyhedra, polygons, sizes, tetrahedralization.

The modules are imported one by one (``from shapedna.geometry.meshing.polygon import polygon_mesh``).
"""
