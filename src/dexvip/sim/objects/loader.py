"""``load_object``: one entry point for library names, ContactDB-format folders and mesh files."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from dexvip.paths import ASSETS_ENV, assets_dir
from dexvip.sim.objects import library
from dexvip.sim.objects.asset import ObjectAsset, ObjectError
from dexvip.sim.objects.folder import OBJECT_FILE, read_folder
from dexvip.sim.objects.meshes import MESH_SUFFIXES, import_mesh

log = logging.getLogger(__name__)

OBJECTS_SUBDIR = "objects"
CONTACTDB_SUBDIR = "contactdb"  # the real ContactDB objects, converted from GRAFF's port
GENERATED_SUBDIR = "generated"  # the objects this project builds (python -m dexvip.sim.objects generate)
_reported_missing: set[str] = set()


def library_dir() -> Path:
    """Folder of the library's objects: ``<assets>/objects`` (``dexvip.paths.assets_dir()``)."""
    return assets_dir() / OBJECTS_SUBDIR


def library_folder(name: str) -> Path:
    """The folder of library object ``name``: ``<assets>/objects/contactdb/<name>`` for the real ContactDB
    objects, ``<assets>/objects/generated/<name>`` for the generated ones."""
    kind = CONTACTDB_SUBDIR if name in library.CONTACTDB_OBJECTS else GENERATED_SUBDIR
    return library_dir() / kind / name


def load_object(spec: str, keep_frame: bool = False, **mesh_options) -> ObjectAsset:
    """The object named by ``spec``: a library name ("mug"), a ContactDB-format folder, or a mesh file path.

    Folders and mesh files are placed with their lowest point on the table (z = 0; ``keep_frame`` keeps the
    file's frame; see ``folder.read_folder`` and ``meshes.import_mesh``). A generated library object whose
    folder is missing is built in memory (reported once per name in a log line). ``mesh_options`` (scale,
    affordance_points, affordance_vertices, coacd_settings, cache) apply to mesh files only.
    """
    if spec in library.LIBRARY:
        if mesh_options:
            raise ObjectError(f"object '{spec}': options {sorted(mesh_options)} apply to mesh files only")
        folder = library_folder(spec)
        generated = spec in library.GENERATED
        if (folder / OBJECT_FILE).is_file():
            asset = read_folder(folder)
            return dataclasses.replace(asset, name=spec, source="generated" if generated else asset.source)
        if not generated:
            raise ObjectError(
                f"ContactDB object '{spec}': its folder {folder} is missing (point {ASSETS_ENV} at a copy of the "
                "repository's assets/)"
            )
        if spec not in _reported_missing:
            _reported_missing.add(spec)
            log.warning("library object '%s' has no asset folder %s; building it in memory", spec, folder)
        return library.build(spec)
    path = Path(spec).expanduser()
    if path.is_dir():
        if mesh_options:
            raise ObjectError(f"object folder {path}: options {sorted(mesh_options)} apply to mesh files only")
        return read_folder(path, keep_frame=keep_frame)
    if path.suffix.lower() in MESH_SUFFIXES:
        return import_mesh(path, keep_frame=keep_frame, **mesh_options)
    if path.exists():
        formats = ", ".join(MESH_SUFFIXES)
        raise ObjectError(f"object '{spec}': {path} is neither an object folder nor a mesh file ({formats})")
    if len(path.parts) > 1 or path.suffix:
        raise ObjectError(f"object '{spec}': no such object folder or mesh file {path}")
    raise ObjectError(
        f"unknown object '{spec}': not a library name ({', '.join(library.LIBRARY)}), an object folder or a mesh file"
    )
