"""The object asset handed to the simulator, and the geometry shared by the builders and loaders.

All arrays are in metres, in the OBJECT frame: z up, the object resting on z = 0 in its canonical upright pose,
x/y origin near the object's centre.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from dexvip.errors import UserError

log = logging.getLogger(__name__)

# Limits the MuJoCo body builder relies on: one mesh geom per piece, MuJoCo takes each piece's convex hull.
MAX_PIECES = 24
MAX_PIECE_VERTICES = 200
MIN_PIECE_VOLUME = 1e-9  # m^3 (1 mm^3): below this a piece is degenerate (flat or a sliver)
NUM_AFFORDANCE_POINTS = 20  # GRAFF / DexVIP Supp. F: M = 20 affordance points
# Surface facing the table within this height cannot be touched, so it is not part of an affordance region.
TABLE_CONTACT_HEIGHT = 0.005  # m
# A file frame kept as it is (keep_frame) may put the object's lowest point at most this far below z = 0.
FRAME_TOLERANCE = 0.002  # m (the world's default env.max_initial_penetration)


class ObjectError(UserError):
    """A user-facing problem with an object: unknown name, unreadable or malformed file, bad affordance data."""


@dataclasses.dataclass(frozen=True, eq=False)
class ObjectAsset:
    """One graspable object, ready to become a MuJoCo body (one convex mesh geom per piece).

    name: object name (library name, ContactDB folder's name, or mesh file stem).
    pieces: convex collision pieces, each (V_i, 3) float64 hull vertices, metres, object frame.
    affordance_points: (20, 3) metres, object frame, farthest-point sampled from the affordance region.
    affordance_region: label of that region ("handle", "body", "grip", "human_contact", ...).
    source: "generated" for library objects, else the ContactDB folder or mesh file it was read from.
    region_pieces: indices into ``pieces`` of the pieces that carry the affordance region.
    """

    name: str
    pieces: tuple[np.ndarray, ...]
    affordance_points: np.ndarray
    affordance_region: str
    source: str
    region_pieces: tuple[int, ...]

    def __post_init__(self) -> None:
        for array in (*self.pieces, self.affordance_points):
            array.setflags(write=False)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds of all pieces, metres, object frame: [min, max]."""
        stacked = np.concatenate(self.pieces)
        return np.stack([stacked.min(axis=0), stacked.max(axis=0)])

    @property
    def size(self) -> np.ndarray:
        """(3,) extent along x, y, z in metres."""
        low, high = self.bounds
        return high - low


def table_offset(vertices: np.ndarray, keep_frame: bool, centre_xy: bool, what: str) -> np.ndarray:
    """(3,) translation (m) that rests the object whose vertices (N, 3) are given on the table, z = 0.

    The lowest vertex goes to z = 0, and with ``centre_xy`` the bounding box's centre to x = y = 0. With
    ``keep_frame`` the file's frame is kept (zero offset), and an object reaching more than ``FRAME_TOLERANCE``
    below z = 0 is an error naming ``what``.
    """
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    if keep_frame:
        if low[2] < -FRAME_TOLERANCE:
            raise ObjectError(
                f"{what}: its lowest point is {-low[2] * 1000:.1f} mm below the table (z = 0) in its file's frame; "
                "load it without keep_frame to rest it on the table"
            )
        return np.zeros(3)
    offset = np.array([0.0, 0.0, -low[2]])
    if centre_xy:
        offset[:2] = -(low[:2] + high[:2]) / 2.0
    return offset


def convex_piece(points: np.ndarray, what: str, max_vertices: int = MAX_PIECE_VERTICES) -> np.ndarray:
    """The hull vertices of ``points`` (at most ``max_vertices``), sorted lexicographically; ``what`` names the piece.

    Hulls with more vertices are reduced to a farthest-point subset of their vertices (an inner approximation: every
    kept point is still a hull vertex). Sorting makes the result independent of the input order.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4 or not np.isfinite(points).all():
        raise ObjectError(f"{what}: a piece needs at least 4 finite 3-D points, got array of shape {points.shape}")
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        reason = str(error).splitlines()[0]
        raise ObjectError(f"{what}: degenerate piece (flat or collinear points): {reason}") from None
    vertices = points[hull.vertices]
    if len(vertices) > max_vertices:
        vertices = vertices[farthest_point_sampling(vertices, max_vertices)]
        hull = ConvexHull(vertices)
        vertices = vertices[hull.vertices]
    if hull.volume < MIN_PIECE_VOLUME:
        raise ObjectError(f"{what}: degenerate piece, volume {hull.volume:.3g} m^3")
    return vertices[np.lexsort(vertices.T[::-1])]


def hull_mesh(vertices: np.ndarray) -> trimesh.Trimesh:
    """Watertight, outward-facing triangle mesh of the convex hull of ``vertices``."""
    return trimesh.convex.convex_hull(vertices)


def farthest_point_sampling(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` points picked greedily, each farthest from those already picked.

    Starts from the point farthest from the centroid, so the result depends on the points only. With fewer
    than ``count`` distinct points, every point is returned once.
    """
    points = np.asarray(points, dtype=np.float64)
    count = min(count, len(points))
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))]
    nearest = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < count:
        index = int(np.argmax(nearest))
        if nearest[index] == 0.0:
            break
        chosen.append(index)
        nearest = np.minimum(nearest, np.linalg.norm(points - points[index], axis=1))
    return np.asarray(chosen)


def affordance_from(points: np.ndarray, what: str, count: int = NUM_AFFORDANCE_POINTS) -> np.ndarray:
    """``count`` farthest-point samples of the candidate ``points`` (N, 3); ``what`` names the object in messages.

    With fewer distinct candidates than ``count``, the sampled ones repeat cyclically (and a warning says so).
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ObjectError(f"{what}: no affordance points (got array of shape {points.shape})")
    if not np.isfinite(points).all():
        raise ObjectError(f"{what}: affordance points contain NaN or infinity")
    chosen = farthest_point_sampling(points, count)
    if len(chosen) < count:
        log.warning("%s: only %d distinct affordance points, repeating them to make %d", what, len(chosen), count)
        chosen = np.resize(chosen, count)
    return points[chosen]


def inside_any(points: np.ndarray, pieces: tuple[np.ndarray, ...], margin: float) -> np.ndarray:
    """(N,) bool: the point lies inside some piece, deeper than ``margin`` metres below its surface."""
    inside = np.zeros(len(points), dtype=bool)
    for vertices in pieces:
        candidates = np.flatnonzero(((points > vertices.min(axis=0)) & (points < vertices.max(axis=0))).all(axis=1))
        if len(candidates):
            equations = ConvexHull(vertices).equations  # rows (n, d): n . p + d <= 0 inside, n of unit length
            depth = points[candidates] @ equations[:, :3].T + equations[:, 3]
            inside[candidates[depth.max(axis=1) < -margin]] = True
    return inside


def plane_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(N,) lower bound of each point's distance to the convex piece (exact inside and over faces; 0 inside)."""
    equations = ConvexHull(vertices).equations
    return np.maximum((points @ equations[:, :3].T + equations[:, 3]).max(axis=1), 0.0)


def pieces_near(points: np.ndarray, pieces: tuple[np.ndarray, ...], tolerance: float) -> tuple[int, ...]:
    """Indices of the pieces within ``tolerance`` metres of at least one of ``points``."""
    return tuple(i for i, vertices in enumerate(pieces) if plane_distance(points, vertices).min() <= tolerance)


def exposed_surface_samples(
    pieces: tuple[np.ndarray, ...], region: tuple[int, ...], count: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Points (and outward normals) sampled uniformly by area on the outer surface of the region's pieces.

    Samples on faces shared with or buried in other pieces (a point 1 mm out along its normal is inside another
    piece), and on faces that face the table within ``TABLE_CONTACT_HEIGHT``, are dropped.
    """
    meshes = [hull_mesh(pieces[i]) for i in region]
    areas = np.array([mesh.area for mesh in meshes])
    rng = np.random.default_rng(seed)
    per_piece = rng.multinomial(count, areas / areas.sum())
    points, normals = [], []
    for mesh, n in zip(meshes, per_piece):
        if n:
            sampled, faces = trimesh.sample.sample_surface(mesh, int(n), seed=rng)
            points.append(sampled)
            normals.append(mesh.face_normals[faces])
    points, normals = np.concatenate(points), np.concatenate(normals)
    keep = ~inside_any(points + 1e-3 * normals, pieces, margin=1e-5)
    keep &= ~((normals[:, 2] < -0.7) & (points[:, 2] < TABLE_CONTACT_HEIGHT))
    return points[keep], normals[keep]


def merge_to_limit(
    pieces: list[np.ndarray], max_pieces: int, what: str, protected: np.ndarray | None = None, seed: int = 0
) -> list[np.ndarray]:
    """Greedily merge pairs of pieces into their joint hull until at most ``max_pieces`` remain.

    Each step merges the pair that buries (leaves more than 1 mm inside the joint hull) the fewest ``protected``
    points (e.g. affordance candidates, (N, 3)), then the fewest samples of the object's outer surface, then adds
    the least volume, among pairs whose bounding boxes lie within 1 cm of each other (all pairs if none do).
    Filling a hollow interior is thus preferred to filling a handle's opening.
    """
    if len(pieces) <= max_pieces:
        return pieces
    original = len(pieces)
    pieces = list(pieces)
    volumes = [ConvexHull(p).volume for p in pieces]
    surface, _ = exposed_surface_samples(tuple(pieces), tuple(range(len(pieces))), 50 * len(pieces), seed)
    protected = np.zeros((0, 3)) if protected is None else np.asarray(protected, dtype=float)

    def buried(hull: ConvexHull, points: np.ndarray) -> np.ndarray:
        return (points @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=1) < -1e-3

    def cost(i: int, j: int) -> tuple[int, int, float]:
        hull = ConvexHull(np.concatenate([pieces[i], pieces[j]]))
        low, high = hull.points.min(axis=0), hull.points.max(axis=0)
        counts = [int(buried(hull, p[((p >= low) & (p <= high)).all(axis=1)]).sum()) for p in (protected, surface)]
        return counts[0], counts[1], hull.volume - volumes[i] - volumes[j]

    def near(i: int, j: int) -> bool:
        gap = np.maximum(pieces[i].min(0) - pieces[j].max(0), pieces[j].min(0) - pieces[i].max(0))
        return bool(gap.max() < 0.01)

    costs = {(i, j): cost(i, j) for i in range(len(pieces)) for j in range(i + 1, len(pieces)) if near(i, j)}
    while len(pieces) > max_pieces:
        if not costs:
            costs = {(i, j): cost(i, j) for i in range(len(pieces)) for j in range(i + 1, len(pieces))}
        i, j = min(costs, key=lambda pair: (costs[pair], pair))
        merged = convex_piece(np.concatenate([pieces[i], pieces[j]]), what)
        pieces[i], volumes[i] = merged, ConvexHull(merged).volume
        del pieces[j], volumes[j]
        hull = ConvexHull(merged)
        # Points the merge buried are inside the object from now on: they no longer count against later merges.
        protected, surface = (
            np.delete(p, nearby[buried(hull, p[nearby])], axis=0)
            for p in (protected, surface)
            for nearby in [np.flatnonzero(((p >= merged.min(axis=0)) & (p <= merged.max(axis=0))).all(axis=1))]
        )
        renumber = {k: k - (k > j) for k in range(len(pieces) + 1) if k != j}
        costs = {
            (renumber[a], renumber[b]): c for (a, b), c in costs.items() if i not in (a, b) and j not in (a, b)
        }
        for k in range(len(pieces)):
            if k != i and near(i, k):
                costs[(min(i, k), max(i, k))] = cost(min(i, k), max(i, k))
    log.info("%s: merged %d convex pieces into %d", what, original, len(pieces))
    return pieces
