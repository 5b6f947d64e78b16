"""Object library of the grasping world: 27 generated objects, ContactDB-format folders, any mesh file.

    load_object(spec) -> ObjectAsset   library name, ContactDB-format folder, or mesh file (OBJ/STL/PLY)
    object_set(name) -> names          all (27), contactdb (16), others (11), quick (3), smoke (1)
    LIBRARY                            the 27 library names

``python -m dexvip.sim.objects generate`` writes the library to ``assets/objects``.
"""

from dexvip.sim.objects.asset import ObjectAsset, ObjectError
from dexvip.sim.objects.library import CONTACTDB_OBJECTS, LIBRARY, OTHER_OBJECTS, object_set
from dexvip.sim.objects.loader import library_dir, load_object
from dexvip.sim.objects.meshes import CoacdSettings

__all__ = [
    "CONTACTDB_OBJECTS",
    "LIBRARY",
    "OTHER_OBJECTS",
    "CoacdSettings",
    "ObjectAsset",
    "ObjectError",
    "library_dir",
    "load_object",
    "object_set",
]
