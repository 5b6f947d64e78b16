# Your own objects: library names, ContactDB-format folders (object.json + pieces/), or mesh files
# (OBJ/STL/PLY, decomposed into convex pieces with coacd and cached). Example:
#   python -m dexvip.train objects=custom 'objects.contactdb_dirs=[/data/contactdb/mug]'
set: null
names: []
contactdb_dirs: []
mesh_files: []
# Folders and mesh files are moved so their lowest point rests on the table (z = 0), mesh files also centred in
# x/y; true keeps the file's frame (an object then reaching below the table is an error).
keep_frame: false
