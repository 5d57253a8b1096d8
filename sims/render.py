"""Offscreen frames of a MuJoCo model at given joint positions, with visual-only decor (boxes, rods, arrows).

The physics model is never changed: the frames come from the caller's own copy of it (whose geom
colours `Frames` may set) and the decor is drawn as user geoms of the render scene
(`mujoco.mjv_initGeom`, after `mjv_updateScene`), which no simulation sees. Needs an OpenGL
context: headless, `MUJOCO_GL=egl` set before mujoco is imported (`GLError` otherwise).
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import mujoco
import numpy as np

STAGE = ('<visual><headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>'
         '<quality shadowsize="2048"/></visual>'
         '<asset><texture type="skybox" builtin="gradient" rgb1="0.97 0.98 1" rgb2="0.75 0.8 0.88" width="64" height="384"/>'
         '</asset>')
LIGHT = '<light directional="true" pos="0 0 3" dir="-0.3 -0.2 -1" diffuse="0.55 0.55 0.55" castshadow="false"/>'


def staged(xml: str, colours=None) -> mujoco.MjModel:
    """The model of an MJCF string with a light sky, a directional light and a brighter headlight added, and the
    geoms named in `colours` ({name: rgba}) painted: visual changes only (same bodies, joints, geoms, physics)."""
    head = xml.index(">", xml.index("<mujoco")) + 1
    xml = xml[:head] + STAGE + xml[head:]
    body = xml.index("<worldbody>") + len("<worldbody>")
    model = mujoco.MjModel.from_xml_string(xml[:body] + LIGHT + xml[body:])
    for name, rgba in (colours or {}).items():
        model.geom(name).rgba[:] = rgba
    return model


class GLError(RuntimeError):
    """MuJoCo could not create its OpenGL context (no display, no EGL/OSMesa)."""


class Decor(NamedTuple):
    """One visual-only geom: kind "box" (a = lo corner, b = hi corner, m) or "capsule"/"arrow" (from a to b, m),
    width the radius [m] (capsule, arrow), rgba in [0, 1]."""
    kind: str
    a: np.ndarray
    b: np.ndarray
    rgba: tuple
    width: float = 0.0


@dataclasses.dataclass(frozen=True)
class Camera:
    """A free camera: the point it looks at [m], its distance [m], azimuth and elevation [deg]."""
    lookat: tuple = (0.0, 0.0, 0.0)
    distance: float = 1.5
    azimuth: float = 90.0
    elevation: float = -20.0

    def mjv(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance, cam.azimuth, cam.elevation = self.distance, self.azimuth, self.elevation
        return cam


def _geom_bounds(model, qposes):
    """(lo, hi) (K·ngeom, 3): each geom's bounding cube (centre ± its bounding-sphere radius) at each qpos."""
    data, lo, hi = mujoco.MjData(model), [], []
    for q in qposes:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        lo.append(data.geom_xpos - model.geom_rbound[:, None])
        hi.append(data.geom_xpos + model.geom_rbound[:, None])
    return np.concatenate(lo), np.concatenate(hi)


def extent(model, qposes):
    """(lo, hi) (3,) [m]: the box around every geom of `model` (its bounding sphere) over qposes (K, nq)."""
    lo, hi = _geom_bounds(model, qposes)
    return lo.min(0), hi.max(0)


def fit_camera(model, qposes, right, points=(), aspect=4 / 3, elevation=-25.0, margin=1.08) -> Camera:
    """A free camera looking across `right` (a horizontal direction that runs left to right in the frame), from
    `elevation` degrees, at the distance where every geom (its bounding sphere) over qposes (K, nq) and the
    extra `points` (each (3,)) are in view, `margin` times further; aspect: width / height of the frame."""
    lo, hi = extent(model, qposes)
    pts = np.concatenate([np.stack([lo, hi]), np.reshape(np.asarray(points, float), (-1, 3))])
    lo, hi = pts.min(0), pts.max(0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    u = np.asarray(right, float) * np.array([1.0, 1.0, 0.0])
    az, el = np.arctan2(u[1], u[0]) + np.pi / 2, np.radians(elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])    # MuJoCo's free camera
    up = np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
    side = np.cross(forward, up)
    centre = (lo + hi) / 2
    rel = corners - centre
    half = np.tan(np.radians(model.vis.global_.fovy) / 2)
    # a corner at depth d + rel·forward is in view when |rel·side| ≤ depth·half·aspect and |rel·up| ≤ depth·half
    need = np.maximum(np.abs(rel @ side) / (half * aspect), np.abs(rel @ up) / half) - rel @ forward
    return Camera(tuple(centre), float(margin * need.max()), float(np.degrees(az)), elevation)


_KINDS = {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "arrow": mujoco.mjtGeom.mjGEOM_ARROW}


def draw(scene: mujoco.MjvScene, decor: Decor):
    """Append one Decor to a render scene's geoms (an offscreen Renderer's scene, a viewer's user_scn)."""
    if scene.ngeom >= scene.maxgeom:
        raise ValueError(f"the render scene holds at most {scene.maxgeom} geoms")
    g = scene.geoms[scene.ngeom]
    a, b = np.asarray(decor.a, np.float64), np.asarray(decor.b, np.float64)
    rgba = np.asarray(decor.rgba, np.float32)
    if decor.kind == "box":
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX, (b - a) / 2, (a + b) / 2, np.eye(3).ravel(), rgba)
    else:
        mujoco.mjv_initGeom(g, _KINDS[decor.kind], np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(g, _KINDS[decor.kind], decor.width, a, b)
    scene.ngeom += 1


class Frames:
    """RGB frames (height, width, 3) uint8 of `model` at joint positions qpos (nq,).

    model: an MjModel the caller owns (its offscreen buffer is enlarged to the size); decor: Decor drawn
    in every frame (e.g. a translucent box). Raises GLError when no OpenGL context can be made.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: Camera, decor=()):
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, int(width))
        model.vis.global_.offheight = max(model.vis.global_.offheight, int(height))
        self.model, self.data, self.camera, self.decor = model, mujoco.MjData(model), camera.mjv(), tuple(decor)
        try:
            self.renderer = mujoco.Renderer(model, int(height), int(width))
        except Exception as e:        # the GL back-ends raise ImportError, RuntimeError, mujoco.FatalError, ...
            raise GLError(f"no OpenGL context for MuJoCo's renderer ({type(e).__name__}: {e})") from e

    def _pose(self, qpos):
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        self.renderer.update_scene(self.data, self.camera)

    def frame(self, qpos, decor=()) -> np.ndarray:
        """The frame at qpos, with the constant decor and this frame's `decor` drawn."""
        self._pose(qpos)
        for d in (*self.decor, *decor):
            draw(self.renderer.scene, d)
        return self.renderer.render().copy()

    def segmentation(self, qpos) -> np.ndarray:
        """(height, width) int32: the model geom id seen at each pixel (−1: background or decor), no decor drawn."""
        self._pose(qpos)
        self.renderer.enable_segmentation_rendering()
        try:
            seg = self.renderer.render().copy()
        finally:
            self.renderer.disable_segmentation_rendering()
        return np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)

    def close(self):
        self.renderer.close()
