"""Vertex sets of convex primitives, in metres; the convex hull of each set is one collision piece.

Every function returns points whose convex hull is the intended shape (a prism, frustum, ellipsoid, capsule,
segment of a swept tube, sector of a vessel wall); ``asset.convex_piece`` turns them into pieces.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import trimesh


# numpy evaluates float64 cos, sin and power with its own SIMD kernels on CPUs with AVX-512 and with the C
# library's functions elsewhere; the two differ in the last bit, which is enough to change a hull's
# triangulation. The shapes evaluate them with the C library's functions (Python's math) on every CPU, so the
# generated assets do not depend on the machine that generates them.
def _elementwise(function, *arrays) -> np.ndarray:
    """``function`` of Python floats applied element by element over the broadcast ``arrays``, as float64."""
    broadcast = np.broadcast_arrays(*(np.asarray(array, dtype=np.float64) for array in arrays))
    values = [function(*args) for args in zip(*(array.ravel().tolist() for array in broadcast))]
    return np.array(values, dtype=np.float64).reshape(broadcast[0].shape)


def cos(angles) -> np.ndarray:
    """Cosine of ``angles`` (radians), the C library's on every CPU."""
    return _elementwise(math.cos, angles)


def sin(angles) -> np.ndarray:
    """Sine of ``angles`` (radians), the C library's on every CPU."""
    return _elementwise(math.sin, angles)


def power(base, exponent) -> np.ndarray:
    """``base ** exponent`` element by element, the C library's on every CPU."""
    return _elementwise(math.pow, base, exponent)


def ellipse(radius_x: float, radius_y: float, z: float, n: int, center=(0.0, 0.0)) -> np.ndarray:
    """(n, 3) points on a horizontal ellipse at height ``z``; a half-step phase puts an edge (not a vertex) at -y."""
    angles = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    return np.column_stack(
        [center[0] + radius_x * cos(angles), center[1] + radius_y * sin(angles), np.full(n, z)]
    )


def frustum(
    radius_bottom: float, radius_top: float, z0: float, z1: float, n: int = 24, center=(0.0, 0.0)
) -> np.ndarray:
    """Vertical circular frustum (a cylinder when the radii match) from z0 to z1."""
    bottom = ellipse(radius_bottom, radius_bottom, z0, n, center)
    return np.vstack([bottom, ellipse(radius_top, radius_top, z1, n, center)])


def box(low, high) -> np.ndarray:
    """The 8 corners of the axis-aligned box [low, high]."""
    corners = np.stack([np.asarray(low, float), np.asarray(high, float)])
    return np.array([[corners[i, 0], corners[j, 1], corners[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def extrude(polygon_xy, z0: float, z1: float) -> np.ndarray:
    """Vertical prism over a convex polygon (K, 2) from z0 to z1."""
    polygon = np.asarray(polygon_xy, float)
    return np.vstack([np.column_stack([polygon, np.full(len(polygon), z)]) for z in (z0, z1)])


@functools.lru_cache(maxsize=4)
def _unit_sphere(subdivisions: int) -> np.ndarray:
    return np.asarray(trimesh.creation.icosphere(subdivisions=subdivisions).vertices, dtype=np.float64)


def ellipsoid(
    radii, center, z_min: float | None = None, z_max: float | None = None, subdivisions: int = 2, n_cut: int = 24
) -> np.ndarray:
    """Ellipsoid with semi-axes ``radii`` at ``center``, optionally cut flat by the planes z = z_min and z = z_max."""
    radii, center = np.asarray(radii, float), np.asarray(center, float)
    points = center + _unit_sphere(subdivisions) * radii
    keep = np.ones(len(points), dtype=bool)
    cuts = []
    for z, side in ((z_min, 1.0), (z_max, -1.0)):
        if z is None:
            continue
        keep &= side * (points[:, 2] - z) >= 0.0
        scale = np.sqrt(max(1.0 - ((z - center[2]) / radii[2]) ** 2, 0.0))
        cuts.append(ellipse(radii[0] * scale, radii[1] * scale, z, n_cut, center[:2]))
    return np.vstack([points[keep], *cuts])


def capsule(start, end, radius: float, subdivisions: int = 1) -> np.ndarray:
    """Capsule: the hull of two spheres of ``radius`` at ``start`` and ``end``."""
    sphere = _unit_sphere(subdivisions) * radius
    return np.vstack([np.asarray(start, float) + sphere, np.asarray(end, float) + sphere])


def _superellipse(width: float, height: float, n: int, exponent: float) -> np.ndarray:
    """(n, 2) points of |u/a|^p + |v/b|^p = 1 (p = 2: ellipse, larger p: rounded rectangle); flat edge at -v."""
    angles = 2.0 * np.pi * np.arange(n) / n - np.pi / 2.0 + np.pi / n
    cosine, sine = cos(angles), sin(angles)
    exponent_uv = 2.0 / exponent
    return np.column_stack(
        [
            0.5 * width * np.sign(cosine) * power(np.abs(cosine), exponent_uv),
            0.5 * height * np.sign(sine) * power(np.abs(sine), exponent_uv),
        ]
    )


def section(center, side, up, width: float, height: float, n: int = 12, exponent: float = 2.0) -> np.ndarray:
    """(n, 3) outline of a superellipse cross-section in the plane of unit vectors ``side`` and ``up`` at ``center``.

    ``width`` is along ``side``, ``height`` along ``up``; with n divisible by 4 the outline has flat edges facing
    +-side and +-up.
    """
    outline = _superellipse(width, height, n, exponent)
    return np.asarray(center, float) + outline[:, :1] * np.asarray(side, float) + outline[:, 1:] * np.asarray(up, float)


def tube(path, side, widths, heights, n: int = 12, exponent: float = 2.0) -> list[np.ndarray]:
    """A bar swept along a polyline: one piece per segment, each the hull of its two end cross-sections.

    path: (K, 3) joint points. side: unit vector across the bar (its "width" direction), perpendicular to the path.
    widths, heights: per-joint cross-section extents (scalars broadcast): width along ``side``, height along
    side x tangent. Interior joints use the bisecting plane, so neighbouring segments share a cross-section and
    leave no gap at a bend. Cross-sections have a flat edge facing -(side x tangent) (down for a level bar).
    """
    path = np.asarray(path, float)
    side = np.asarray(side, float) / np.linalg.norm(side)
    widths = np.broadcast_to(np.asarray(widths, float), len(path))
    heights = np.broadcast_to(np.asarray(heights, float), len(path))
    directions = np.diff(path, axis=0)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    tangents = np.vstack([directions[:1], directions[:-1] + directions[1:], directions[-1:]])
    sections = []
    for point, tangent, width, height in zip(path, tangents, widths, heights):
        up = np.cross(tangent - side * (side @ tangent), side)
        sections.append(section(point, side, up / np.linalg.norm(up), width, height, n, exponent))
    return [np.vstack([sections[k], sections[k + 1]]) for k in range(len(path) - 1)]


def wall_sectors(
    profile, thickness: float, n_segments: int, n_arc: int = 3, center=(0.0, 0.0), angle_offset: float = 0.0
) -> list[np.ndarray]:
    """Wall of a vessel of revolution about the vertical axis through ``center``, as convex sectors.

    profile: (K, 2) rows (z, outer radius), bottom to top; each band between consecutive rows is cut into
    ``n_segments`` angular sectors (K-1 bands x n_segments pieces). The sector's hull replaces the inner arc by
    its chord, so the wall is slightly thicker mid-sector (by r (1 - cos(pi / n_segments))).
    """
    profile = np.asarray(profile, float)
    edges = angle_offset + 2.0 * np.pi * np.arange(n_segments + 1) / n_segments
    pieces = []
    for (z0, r0), (z1, r1) in zip(profile[:-1], profile[1:]):
        for a0, a1 in zip(edges[:-1], edges[1:]):
            outer = np.linspace(a0, a1, n_arc + 1)
            inner = np.array([a0, a1])
            points = []
            for z, radius in ((z0, r0), (z1, r1)):
                for angles, r in ((outer, radius), (inner, radius - thickness)):
                    points.append(
                        np.column_stack(
                            [center[0] + r * cos(angles), center[1] + r * sin(angles), np.full(len(angles), z)]
                        )
                    )
            pieces.append(np.vstack(points))
    return pieces


def ring_sectors(
    center_xy,
    radius_outer: float,
    radius_inner: float,
    z0: float,
    z1: float,
    n_segments: int,
    angle_offset: float = 0.0,
) -> list[np.ndarray]:
    """A flat vertical-axis ring (annulus from z0 to z1) as ``n_segments`` convex sectors.

    Sector k spans the angles ``angle_offset + 2 pi [k, k + 1] / n_segments`` (radians, from +x toward +y).
    """
    profile = [(z0, radius_outer), (z1, radius_outer)]
    return wall_sectors(profile, radius_outer - radius_inner, n_segments, center=center_xy, angle_offset=angle_offset)


def rotate_y(points: np.ndarray, angle: float) -> np.ndarray:
    """Rotate points about the y axis by ``angle`` radians (right-handed: +x turns toward -z)."""
    c, s = math.cos(angle), math.sin(angle)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.asarray(points, float) @ rotation.T
