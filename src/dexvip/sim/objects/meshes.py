"""Any single mesh file (OBJ / STL / PLY) as an object: convex decomposition with CoACD, cached on disk.

The mesh is taken in metres (times ``scale``), placed resting on z = 0 and centred in x/y by its bounding box;
its +z is taken as up. The decomposition of a file depends only on its bytes and the CoACD settings, so it is
cached under ``<cache>/coacd/`` (``dexvip.paths.cache_dir()``) by file hash and settings.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import tempfile
import zipfile
from pathlib import Path

import coacd
import numpy as np
import trimesh

from dexvip.paths import cache_dir
from dexvip.sim.objects.asset import (
    MAX_PIECE_VERTICES,
    MAX_PIECES,
    TABLE_CONTACT_HEIGHT,
    ObjectAsset,
    ObjectError,
    affordance_from,
    convex_piece,
    merge_to_limit,
    pieces_near,
    table_offset,
)
from dexvip.sim.objects.folder import read_mesh

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply")
ANNOTATED_REGION = "annotated"  # region label of user-given affordance points
SURFACE_REGION = "surface"  # region label when no affordance is given: the whole surface
SURFACE_SAMPLES = 4000
REGION_TOLERANCE = 0.005  # m


@dataclasses.dataclass(frozen=True)
class CoacdSettings:
    """Arguments of ``coacd.run_coacd`` (CoACD's defaults, at most ``MAX_PIECES`` hulls of <= 200 vertices).

    threshold: concavity tolerance (smaller: more, tighter pieces). resolution: surface samples for the
    concavity metric. preprocess_resolution: voxel resolution of the manifold pre-pass. mcts_*: search effort.
    """

    threshold: float = 0.05
    resolution: int = 2000
    preprocess_resolution: int = 50
    mcts_nodes: int = 20
    mcts_iterations: int = 150
    mcts_max_depth: int = 3
    max_convex_hull: int = MAX_PIECES
    max_ch_vertex: int = MAX_PIECE_VERTICES
    seed: int = 0

    def key(self) -> str:
        return hashlib.sha256(json.dumps(dataclasses.asdict(self), sort_keys=True).encode()).hexdigest()[:12]


def _decompose(vertices: np.ndarray, faces: np.ndarray, settings: CoacdSettings) -> list[np.ndarray]:
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces), **dataclasses.asdict(settings))
    return [np.asarray(part_vertices, dtype=np.float64) for part_vertices, _ in parts]


def decomposition(
    path: Path, digest: str, mesh: trimesh.Trimesh, settings: CoacdSettings, cache: Path | None
) -> list[np.ndarray]:
    """CoACD hulls (vertex arrays, file frame) of ``mesh``, read from ``path`` whose SHA-256 is ``digest``.

    Taken from the cache when present; otherwise computed and stored there (a cache that cannot be written is
    reported and skipped).
    """
    cache_file = (cache if cache is not None else cache_dir() / "coacd") / f"{digest[:40]}-{settings.key()}.npz"
    if cache_file.is_file():
        try:
            with np.load(cache_file) as stored:
                return [stored[f"piece_{i}"] for i in range(len(stored.files))]
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            log.warning("unreadable CoACD cache %s (%s); decomposing %s again", cache_file, error, path)
    log.info("decomposing %s with CoACD (cached in %s)", path, cache_file)
    parts = _decompose(np.asarray(mesh.vertices), np.asarray(mesh.faces), settings)
    try:
        cache_file.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=cache_file.parent, suffix=".npz", delete=False) as handle:
            np.savez(handle, **{f"piece_{i}": part for i, part in enumerate(parts)})
        os.replace(handle.name, cache_file)
    except OSError as error:
        log.warning("cannot write the CoACD cache %s (%s)", cache_file, error)
    return parts


def _points_file(path: Path, what: str) -> np.ndarray:
    try:
        points = np.load(path) if path.suffix == ".npy" else np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as error:
        raise ObjectError(f"{what}: cannot read affordance points file {path} ({error})") from None
    return np.asarray(points, dtype=float)


def import_mesh(
    path: str | os.PathLike,
    *,
    scale: float = 1.0,
    affordance_points: str | os.PathLike | np.ndarray | None = None,
    affordance_vertices=None,
    coacd_settings: CoacdSettings = CoacdSettings(),
    cache: Path | None = None,
    keep_frame: bool = False,
) -> ObjectAsset:
    """A mesh file as an object, decomposed into convex pieces, scaled, and placed: its bounding box centred on
    x = y = 0 with its lowest point on the table (z = 0), or in the file's frame with ``keep_frame``.

    affordance_points: (N, 3) points in the mesh file's frame and units (before ``scale`` and placement), as an
    array or a ``.npy`` / whitespace-separated text file. affordance_vertices: indices into the file's vertices as
    trimesh reads them with ``process=False`` (for STL the facet-vertex list, three per facet). With neither, the
    whole surface is the region (and a warning says so). cache: decomposition cache folder, default
    ``<cache_dir()>/coacd``.
    """
    path = Path(path).expanduser()
    what = f"object '{path.stem}'"
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectError(f"{what}: unsupported mesh format {path} (use {', '.join(MESH_SUFFIXES)})")
    if not np.isfinite(scale) or scale <= 0:
        raise ObjectError(f"{what}: scale must be positive, got {scale}")
    stored = read_mesh(path, what)
    raw = np.asarray(stored.vertices)
    mesh = trimesh.Trimesh(stored.vertices, stored.faces)  # vertices merged: what CoACD and surface sampling want
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    offset = table_offset(np.asarray(mesh.vertices) * scale, keep_frame, centre_xy=True, what=f"{what} ({path})")
    hulls = decomposition(path, digest, mesh, coacd_settings, cache)
    pieces = []
    for i, hull in enumerate(hulls):
        try:
            pieces.append(convex_piece(hull * scale + offset, f"{what} CoACD piece {i}"))
        except ObjectError as error:
            log.info("dropping a degenerate CoACD piece: %s", error)
    if not pieces:
        raise ObjectError(f"{what}: CoACD produced no usable convex piece for {path}")
    pieces = tuple(merge_to_limit(pieces, MAX_PIECES, what))

    if affordance_points is not None and affordance_vertices is not None:
        raise ObjectError(f"{what}: give affordance points or affordance vertex indices, not both")
    if affordance_vertices is not None:
        indices = np.asarray(affordance_vertices)
        if indices.ndim != 1 or not np.issubdtype(indices.dtype, np.integer) or len(indices) == 0:
            raise ObjectError(f"{what}: affordance vertices must be a non-empty list of integers")
        bad = indices[(indices < 0) | (indices >= len(raw))]
        if len(bad):
            raise ObjectError(f"{what}: affordance vertex {bad[0]} out of range ({path} has {len(raw)} vertices)")
        candidates, region = raw[indices] * scale + offset, ANNOTATED_REGION
    elif affordance_points is not None:
        given = affordance_points
        points = _points_file(Path(given), what) if isinstance(given, (str, os.PathLike)) else np.asarray(given, float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ObjectError(f"{what}: affordance points must be (N, 3), got shape {points.shape}")
        candidates, region = points * scale + offset, ANNOTATED_REGION
    else:
        log.warning("%s: no affordance points given for %s; using the whole surface", what, path)
        placed = trimesh.Trimesh(np.asarray(mesh.vertices) * scale + offset, mesh.faces, process=False)
        rng = np.random.default_rng(int(digest[:8], 16))
        samples, faces = trimesh.sample.sample_surface(placed, SURFACE_SAMPLES, seed=rng)
        facing_table = (placed.face_normals[faces][:, 2] < -0.7) & (samples[:, 2] < TABLE_CONTACT_HEIGHT)
        candidates, region = samples[~facing_table], SURFACE_REGION
    points = affordance_from(candidates, what)
    return ObjectAsset(
        name=path.stem, pieces=pieces, affordance_points=points, affordance_region=region, source=str(path),
        region_pieces=pieces_near(points, pieces, REGION_TOLERANCE),
    )
