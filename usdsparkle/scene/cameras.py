"""UsdGeomCamera -> CameraData in metres, and the framing camera used when there is none.

Focal length, apertures and offsets are in tenths of a scene unit (Gf.Camera.FOCAL_LENGTH_UNIT
= 0.1), so metres = value x 0.1 x metersPerUnit (millimetres only at metersPerUnit 0.01); the
clipping range is in scene units. The camera's world matrix is orthonormalised (scale and shear
removed) so that camera_to_world is a rigid motion the renderer can invert.
"""
from __future__ import annotations

import numpy as np
from pxr import Gf, Usd, UsdGeom

from .errors import SceneError
from .types import CameraData

LENS_UNIT = Gf.Camera.FOCAL_LENGTH_UNIT  # 0.1 scene units
FRAMING_FOCAL_LENGTH = 0.050  # metres (usdrecord's 50 mm default camera)
FRAMING_APERTURE = (0.036, 0.024)  # metres
FRAMING_AZIMUTH = 35.0  # degrees from the front axis towards +X
FRAMING_ELEVATION = 25.0  # degrees above the horizon
# The box fills the view to 1 / FRAMING_FIT of the narrower half-angle, leaving a margin round
# it as usdview's "frame all" does (stageView.resetCam's frameFit = 1.1); without it the
# box's nearest corners touched the frame's edge.
FRAMING_FIT = 1.1


def rigid(m: np.ndarray) -> np.ndarray:
    """`m` with its 3x3 part replaced by the nearest right-handed rotation that keeps the
    viewing axis (-Z) and the up direction (+Y)."""
    out = np.array(m, dtype=np.float64)
    back = out[:3, 2] / (np.linalg.norm(out[:3, 2]) or 1.0)
    up = out[:3, 1] - back * np.dot(out[:3, 1], back)
    up /= np.linalg.norm(up) or 1.0
    out[:3, 0] = np.cross(up, back)
    out[:3, 1] = up
    out[:3, 2] = back
    return out


def _number(value) -> str:
    return "unset" if value is None else f"{float(value):g}"


def _time_text(tc: Usd.TimeCode) -> str:
    return "" if tc.IsDefault() else f" at time {tc.GetValue():g}"


def camera_problems(prim: Usd.Prim, world: np.ndarray, tc: Usd.TimeCode
                    ) -> list[tuple[str, str]]:
    """(attribute, why) for each value of the camera that no image can be made from: a focal
    length or aperture that is not a positive finite number (a projection divides by them),
    a clipping range that is not 0 < near < far, a transform that is not finite or scales an
    axis to zero (the view matrix cannot be inverted). The loader refuses such a camera and
    the validator reports each of these with the same words."""
    cam = UsdGeom.Camera(prim)
    when = _time_text(tc)
    found = []
    perspective = str(cam.GetProjectionAttr().Get(tc)) != "orthographic"
    names = (["focalLength"] if perspective else []) + ["horizontalAperture",
                                                       "verticalAperture"]
    for name in names:
        value = prim.GetAttribute(name).Get(tc)
        if value is None or not np.isfinite(value) or value <= 0:
            found.append((name, f"{name} is {_number(value)}{when}: a camera needs a positive, finite "
                                f"{name} (the projection divides by it)"))
    for name in ("horizontalApertureOffset", "verticalApertureOffset"):
        value = prim.GetAttribute(name).Get(tc)
        if value is not None and not np.isfinite(value):
            found.append((name, f"{name} is {_number(value)}{when}: it must be finite"))
    clip = cam.GetClippingRangeAttr().Get(tc)
    if clip is not None:
        near, far = float(clip[0]), float(clip[1])
        if not (np.isfinite(near) and np.isfinite(far) and 0.0 < near < far):
            found.append(("clippingRange", f"clippingRange is ({near:g}, {far:g}){when}: it "
                                           f"must be finite with 0 < near < far"))
    m = np.asarray(world, dtype=np.float64)
    axes = np.linalg.norm(m[:3, :3], axis=0) if np.isfinite(m).all() else None
    if axes is None or not (axes > 1e-12 * max(1.0, float(axes.max()))).all() \
            or abs(np.linalg.det(m[:3, :3])) <= 1e-30 * float(np.prod(axes)):
        ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
        scale_op = next((op for op in ops if op.GetOpType() == UsdGeom.XformOp.TypeScale), None)
        attr = scale_op.GetAttr().GetName() if scale_op else "xformOpOrder"
        found.append((attr, f"the camera's world transform{when} is not finite or has a zero "
                            f"scale (axis lengths {', '.join(f'{a:g}' for a in (axes if axes is not None else []))}): "
                            f"no view can be computed; check the scale of the camera and its "
                            f"ancestors"))
    return found


def read_camera(prim: Usd.Prim, world: np.ndarray, tc: Usd.TimeCode, mpu: float) -> CameraData:
    """The camera at `tc` in metres; raises SceneError naming the camera and the attribute
    when `camera_problems` finds a value no image can be made from."""
    problems = camera_problems(prim, world, tc)
    if problems:
        attribute, why = problems[0]
        more = "; ".join(w for _, w in problems[1:])
        raise SceneError(why + (f"; also {more}" if more else ""), prim=str(prim.GetPath()),
                         attribute=attribute)
    cam = UsdGeom.Camera(prim)
    lens = LENS_UNIT * mpu

    def get(attr):
        return float(attr.Get(tc))

    near, far = cam.GetClippingRangeAttr().Get(tc)
    projection = str(cam.GetProjectionAttr().Get(tc))
    return CameraData(
        prim_path=str(prim.GetPath()), camera_to_world=rigid(world),
        projection="orthographic" if projection == "orthographic" else "perspective",
        focal_length=get(cam.GetFocalLengthAttr()) * lens,
        horizontal_aperture=get(cam.GetHorizontalApertureAttr()) * lens,
        vertical_aperture=get(cam.GetVerticalApertureAttr()) * lens,
        horizontal_aperture_offset=get(cam.GetHorizontalApertureOffsetAttr()) * lens,
        vertical_aperture_offset=get(cam.GetVerticalApertureOffsetAttr()) * lens,
        near=float(near) * mpu, far=float(far) * mpu)


def framing_view_axes(up_axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World (right, up, back) axes of the framing camera: a three-quarter view, turned
    FRAMING_AZIMUTH degrees from the stage's front axis (+Z on a Y-up stage, -Y on a Z-up
    one) towards +X and raised FRAMING_ELEVATION degrees. A card facing the front, one facing
    the side and a ground plane are all seen obliquely, never edge-on."""
    az, el = np.radians(FRAMING_AZIMUTH), np.radians(FRAMING_ELEVATION)
    if up_axis == "Z":
        front, side, up_world = -np.eye(3)[1], np.eye(3)[0], np.eye(3)[2]
    else:
        front, side, up_world = np.eye(3)[2], np.eye(3)[0], np.eye(3)[1]
    back = np.cos(el) * (np.cos(az) * front + np.sin(az) * side) + np.sin(el) * up_world
    right = np.cross(up_world, back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    return right, up, back


def framing_camera(bounds_min, bounds_max, up_axis: str, aspect: float | None = None
                   ) -> CameraData:
    """A 50 mm camera that sees the whole world box when the stage has no camera, from the
    three-quarter view of `framing_view_axes`. (usdrecord's own framing camera looks straight
    down the front axis, which shows a ground plane edge-on: nothing at all.)

    `aspect` is the image's width / height (times the pixel aspect): the camera keeps the
    50 mm lens's 24 mm vertical aperture, as the renderer does, and its horizontal aperture
    becomes 24 mm x aspect, so each image direction has its own half-angle. The distance is
    the smallest at which every corner of the box lies inside both half-angles, shrunk by
    FRAMING_FIT for a margin: a corner at lateral offsets (x, y) and depth z towards the
    camera needs distance >= z + max(|x| / t_x, |y| / t_y), t = tan(half-angle) /
    FRAMING_FIT. Without an aspect the horizontal half-angle is taken as the vertical one,
    which keeps the box in view in any image at least as wide as it is tall.
    """
    lo, hi = np.asarray(bounds_min, dtype=np.float64), np.asarray(bounds_max, dtype=np.float64)
    if not np.all(hi >= lo):
        lo, hi = np.full(3, -0.5), np.full(3, 0.5)
    centre = 0.5 * (lo + hi)
    half = np.maximum(0.5 * (hi - lo), 1e-4 * max(float(np.max(hi - lo)), 1e-3))
    right, up, back = framing_view_axes(up_axis)  # the camera looks along -back
    vertical = FRAMING_APERTURE[1]
    usable = aspect is not None and np.isfinite(aspect) and aspect > 0
    horizontal = vertical * float(aspect) if usable else FRAMING_APERTURE[0]
    tan_y = 0.5 * vertical / FRAMING_FOCAL_LENGTH / FRAMING_FIT
    tan_x = tan_y * (float(aspect) if usable else 1.0)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    corners = signs * half  # relative to the centre
    x, y, z = corners @ right, corners @ up, corners @ back
    distance = float(np.max(z + np.maximum(np.abs(x) / tan_x, np.abs(y) / tan_y)))
    depth = float(np.max(np.abs(z)))
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = right, up, back
    m[:3, 3] = centre + distance * back
    radius = float(np.linalg.norm(half))
    near = max(distance - depth, 1e-4 * distance) * 0.5
    far = (distance + radius) * 2.0
    return CameraData(prim_path=None, camera_to_world=m, focal_length=FRAMING_FOCAL_LENGTH,
                      horizontal_aperture=horizontal, vertical_aperture=vertical,
                      near=near, far=far)
