# Your own objects: library names, ContactDB-format folders (object.json + pieces/), or mesh files
# (OBJ/STL/PLY, decomposed into convex pieces with coacd and cached). Example:
#   python -m dexvip.train objects=custom 'objects.contactdb_dirs=[/data/contactdb/mug]'
set: null
names: []
contactdb_dirs: []
mesh_files: []
