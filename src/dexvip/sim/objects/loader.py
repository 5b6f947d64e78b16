"""``load_object``: one entry point for library names, ContactDB-format folders and mesh files."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from dexvip.paths import assets_dir
from dexvip.sim.objects import library
from dexvip.sim.objects.asset import ObjectAsset, ObjectError
from dexvip.sim.objects.folder import OBJECT_FILE, read_folder
from dexvip.sim.objects.meshes import MESH_SUFFIXES, import_mesh

log = logging.getLogger(__name__)

OBJECTS_SUBDIR = "objects"
_reported_missing: set[str] = set()


def library_dir() -> Path:
    """Folder of the generated library objects: ``<assets>/objects`` (``dexvip.paths.assets_dir()``)."""
    return assets_dir() / OBJECTS_SUBDIR


def load_object(spec: str, **mesh_options) -> ObjectAsset:
    """The object named by ``spec``: a library name ("mug"), a ContactDB-format folder, or a mesh file path.

    Library objects are read from ``<assets>/objects/<name>``; if that folder is missing the object is built in
    memory (reported once per name in a log line). ``mesh_options`` (scale, affordance_points,
    affordance_vertices, coacd_settings, cache) apply to mesh files only; see ``meshes.import_mesh``.
    """
    if spec in library.LIBRARY:
        if mesh_options:
            raise ObjectError(f"object '{spec}': options {sorted(mesh_options)} apply to mesh files only")
        folder = library_dir() / spec
        if (folder / OBJECT_FILE).is_file():
            return dataclasses.replace(read_folder(folder), name=spec, source="generated")
        if spec not in _reported_missing:
            _reported_missing.add(spec)
            log.warning("library object '%s' has no asset folder %s; building it in memory", spec, folder)
        return library.build(spec)
    path = Path(spec).expanduser()
    if path.is_dir():
        if mesh_options:
            raise ObjectError(f"object folder {path}: options {sorted(mesh_options)} apply to mesh files only")
        return read_folder(path)
    if path.suffix.lower() in MESH_SUFFIXES:
        return import_mesh(path, **mesh_options)
    if path.exists():
        formats = ", ".join(MESH_SUFFIXES)
        raise ObjectError(f"object '{spec}': {path} is neither an object folder nor a mesh file ({formats})")
    if len(path.parts) > 1 or path.suffix:
        raise ObjectError(f"object '{spec}': no such object folder or mesh file {path}")
    raise ObjectError(
        f"unknown object '{spec}': not a library name ({', '.join(library.LIBRARY)}), an object folder or a mesh file"
    )
