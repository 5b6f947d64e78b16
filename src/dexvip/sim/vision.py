"""Egocentric RGB, depth and affordance map from one render pass.

dm_control's camera observables render RGB and depth in two passes; here one ``mjr_render`` fills the
offscreen buffer and one ``mjr_readPixels`` reads both. Shadows and reflections are off (the arena's
materials) and the hand's visual meshes are hidden in favour of its collision capsules, which draw far
fewer triangles. The affordance map is the tracked affordance points
projected through the same pinhole camera and splatted into the image: no second render. Points behind
the camera or outside the image are dropped; occlusion is not tested (the points are tracked, Supp. F).
"""

from __future__ import annotations

import mujoco
import numpy as np

# Geom groups drawn: 0 = table, floor and active object, 4 = the hand's collision geoms.
_SCENE_GROUP = 0
_DRAWN_GROUPS = (_SCENE_GROUP, 4)


class EgocentricVision:
    """Renders the hand camera once per control step; ``rgb`` (3, H, W) uint8, ``depth`` (1, H, W) metres
    (float32), ``affordance_map`` (1, H, W) float32 in {0, 1}."""

    def __init__(self, camera_element, image_size: int, splat_radius: int):
        self._camera_element = camera_element
        self._size = image_size
        self._radius = splat_radius
        self.rgb = np.zeros((3, image_size, image_size), np.uint8)
        self.depth = np.zeros((1, image_size, image_size), np.float32)
        self.affordance_map = np.zeros((1, image_size, image_size), np.float32)

    def after_compile(self, physics) -> None:
        model = physics.model.ptr
        self._camera_id = physics.bind(self._camera_element).element_id
        self._scene = mujoco.MjvScene(model, maxgeom=500)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        for group in _DRAWN_GROUPS:
            self._option.geomgroup[group] = 1
        self._option.sitegroup[:] = 0
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = self._camera_id
        self._viewport = mujoco.MjrRect(0, 0, self._size, self._size)
        self._rgb_buffer = np.empty((self._size, self._size, 3), np.uint8)
        self._depth_buffer = np.empty((self._size, self._size), np.float32)
        extent = physics.model.stat.extent
        self._znear = physics.model.vis.map.znear * extent
        self._zfar = physics.model.vis.map.zfar * extent
        fovy = np.deg2rad(physics.model.cam_fovy[self._camera_id])
        self._focal = 0.5 * self._size / np.tan(0.5 * fovy)
        self._physics = physics

    def update(self, physics, aff_points: np.ndarray) -> None:
        """Render the current state and splat ``aff_points`` ((20, 3), world, m)."""
        context = physics.contexts

        def render():
            con = context.mujoco.ptr
            mujoco.mjv_updateScene(
                physics.model.ptr, physics.data.ptr, self._option, None, self._camera,
                mujoco.mjtCatBit.mjCAT_ALL, self._scene,
            )
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
            mujoco.mjr_render(self._viewport, self._scene, con)
            mujoco.mjr_readPixels(self._rgb_buffer, self._depth_buffer, self._viewport, con)

        with context.gl.make_current() as gl:
            gl.call(render)
        # OpenGL rows run bottom-up; the non-linear depth buffer maps to metres by the near/far planes.
        self.rgb = np.ascontiguousarray(self._rgb_buffer[::-1].transpose(2, 0, 1))
        buffer = self._depth_buffer[::-1]
        depth = self._znear / (1.0 - buffer * (1.0 - self._znear / self._zfar))
        self.depth = depth[None].astype(np.float32)
        self.splat(physics, aff_points)

    def splat(self, physics, aff_points: np.ndarray) -> None:
        """Redraw ``affordance_map`` alone for ``aff_points`` ((20, 3), world, m) in the current camera pose (the
        points changed, the view did not)."""
        self.affordance_map = self._splat(physics, aff_points)

    def region_mask(self, physics, geom_ids: np.ndarray) -> np.ndarray:
        """(1, H, W) float32 in {0, 1}: the pixels of the current view whose nearest surface other than the
        hand's is one of ``geom_ids`` (MuJoCo geom ids), by dm_control's segmentation render of the same camera
        with the hand hidden: the hand's geoms are drawn translucent, so the RGB image shows what lies behind
        them, and the mask does too."""
        segmentation = physics.render(self._size, self._size, camera_id=self._camera_id, segmentation=True,
                                      scene_option=self.scene_without_hand())
        is_geom = segmentation[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        return (is_geom & np.isin(segmentation[..., 0], geom_ids))[None].astype(np.float32)

    @staticmethod
    def scene_without_hand():
        """dm_control scene options drawing the table, the floor and the active object only."""
        from dm_control.mujoco.wrapper.core import MjvOption

        option = MjvOption()
        option.geomgroup[:] = 0
        option.geomgroup[_SCENE_GROUP] = 1
        option.sitegroup[:] = 0
        return option

    def project(self, physics, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel rows, columns and a visibility mask of world points ((N, 3), m) in the hand camera."""
        position = physics.data.cam_xpos[self._camera_id]
        rotation = physics.data.cam_xmat[self._camera_id].reshape(3, 3)
        local = (points - position) @ rotation  # camera frame: x right, y up, looking along -z
        ahead = -local[:, 2]
        safe = np.where(ahead > 1e-6, ahead, 1.0)
        cols = 0.5 * self._size + self._focal * local[:, 0] / safe
        rows = 0.5 * self._size - self._focal * local[:, 1] / safe
        visible = (ahead > 1e-6) & (cols >= 0) & (cols < self._size) & (rows >= 0) & (rows < self._size)
        return rows.astype(int), cols.astype(int), visible

    def back_project(self, physics, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """World points (N, 3), m, seen at pixel centres (``rows``, ``cols``) at ``depth`` (N,) metres along
        the camera's axis: the inverse of ``project``."""
        position = physics.data.cam_xpos[self._camera_id]
        rotation = physics.data.cam_xmat[self._camera_id].reshape(3, 3)
        x = (np.asarray(cols) + 0.5 - 0.5 * self._size) * depth / self._focal
        y = (0.5 * self._size - (np.asarray(rows) + 0.5)) * depth / self._focal
        local = np.stack([x, y, -np.asarray(depth, np.float64)], axis=-1)
        return position + local @ rotation.T

    def _splat(self, physics, points: np.ndarray) -> np.ndarray:
        image = np.zeros((1, self._size, self._size), np.float32)
        rows, cols, visible = self.project(physics, points)
        r = self._radius
        for row, col in zip(rows[visible], cols[visible]):
            image[0, max(row - r, 0) : row + r + 1, max(col - r, 0) : col + r + 1] = 1.0
        return image
