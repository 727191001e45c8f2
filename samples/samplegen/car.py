"""A procedural car-like body and wheels for the showroom sample.

The body is a loft of superellipse cross-sections along the car's length (X forward, Y up,
Z across): a profile sets the floor line (with wheel arches) and the roof line (bonnet,
windscreen, roof, rear window, boot), the sections narrow towards the roof (tumblehome) and
round off towards both ends. The windows are separate panels lying just outside that surface,
bounded by curves of its shape. Everything is vectorised over the (length, around) grid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry as geo

HALF_LENGTH = 2.25
HALF_WIDTH = 0.92
WHEEL_X = (-1.38, 1.38)  # rear, front axle
WHEEL_RADIUS = 0.34
WHEEL_WIDTH = 0.24
WHEEL_Z = HALF_WIDTH - WHEEL_WIDTH / 2.0 - 0.02
BELT_LINE = 0.98  # height where the side windows start
ARCH_RADIUS = 0.45
ARCH_CENTRE_Y = 0.30
FLOOR_Y = 0.30


def _smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _smooth_max(a: np.ndarray, b: np.ndarray, sharpness: float = 60.0) -> np.ndarray:
    """A max with the corner rounded over about 1/sharpness metres."""
    hi = np.maximum(a, b)
    return hi + np.log(np.exp(sharpness * (a - hi)) + np.exp(sharpness * (b - hi))) / sharpness


def floor_line(x: np.ndarray) -> np.ndarray:
    """Height of the body's underside: the sill, raised into an arch over each wheel."""
    y = np.full_like(x, FLOOR_Y)
    for wheel_x in WHEEL_X:
        inside = np.clip(ARCH_RADIUS ** 2 - (x - wheel_x) ** 2, 0.0, None)
        y = _smooth_max(y, ARCH_CENTRE_Y + np.sqrt(inside))
    return y


def roof_line(x: np.ndarray) -> np.ndarray:
    """Height of the body's top: boot (rear) at 1.0 m, bonnet (front) at 0.93 m, and the cabin
    rising to 1.42 m between the rear window and the windscreen."""
    deck = 0.965 - 0.035 * x / HALF_LENGTH
    cabin = _smoothstep(-1.55, -0.8, x) * (1.0 - _smoothstep(0.05, 0.85, x))
    return deck + 0.46 * cabin


def _end_taper(x: np.ndarray, front: float, rear: float) -> np.ndarray:
    """1 along the middle, falling to 0 at both ends like a superellipse of exponent
    `front` (x > 0) or `rear` (x < 0)."""
    m = np.where(x > 0.0, front, rear)
    return np.clip(1.0 - np.abs(x / HALF_LENGTH) ** m, 0.0, 1.0) ** (1.0 / m)


def _x_of_u(u: np.ndarray) -> np.ndarray:
    """Position along the length of the body's u parameter: denser near the ends, where the
    shape turns, but not too sparse in the middle (increasing in u)."""
    return -HALF_LENGTH * (0.6 * np.cos(np.pi * u) + 0.4 * (1.0 - 2.0 * u))


def _section(x: np.ndarray, tips: np.ndarray | bool = False):
    """(centre height, half height, width taper, height taper) of the cross-section at x."""
    bottom, top = floor_line(x), roof_line(x)
    centre, half_height = (top + bottom) / 2.0, (top - bottom) / 2.0
    # Exactly 0 at the two tips: there 1 - |x/a|^m cancels, and its root would turn a last-bit
    # difference in cos into a 0.4 mm one.
    width_taper = np.where(tips, 0.0, _end_taper(x, front=3.6, rear=4.5))
    height_taper = np.where(tips, 0.0, _end_taper(x, front=2.6, rear=3.2))
    return centre, half_height, width_taper, height_taper


SECTION_EXPONENT = 2.0 / 5.0  # superellipse n = 5: flat sides, rounded edges


def _section_point(x: np.ndarray, theta: np.ndarray, tips: np.ndarray | bool = False
                   ) -> np.ndarray:
    """Body point at x along the length and angle theta round the section (0: the +Z side,
    pi/2: the top)."""
    centre, half_height, width_taper, height_taper = _section(x, tips)
    across = np.sign(np.cos(theta)) * np.abs(np.cos(theta)) ** SECTION_EXPONENT
    up = np.sign(np.sin(theta)) * np.abs(np.sin(theta)) ** SECTION_EXPONENT
    y = centre + half_height * up * height_taper
    tumblehome = 1.0 - 0.3 * _smoothstep(BELT_LINE, 1.45, y)
    z = HALF_WIDTH * across * width_taper * tumblehome
    return np.stack([x, y, z], axis=-1)


def body_surface(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Body point at (u along the length, v around the section), both in [0, 1]."""
    return _section_point(_x_of_u(u), geo.TAU * v, tips=(u == 0.0) | (u == 1.0))


# The glass: panels that follow the body's surface GLASS_LIFT outside it, each bounded by
# curves of the body's own shape (the belt line, a roof rail below the roof line, the B
# pillar, the two ends of the windscreen and the rear window), so their edges are as smooth as
# the tessellation of the curve, whatever the body's grid. (Windows picked as faces of the
# body's grid had the grid's saw-tooth for an edge wherever a curve crossed it.)
BELT_Y = BELT_LINE + 0.03  # bottom edge of the side windows
ROOF_RAIL = 0.06  # painted strip between the side windows and the roof line
B_PILLAR = (-0.48, -0.36)  # x range of the B pillar, between the side windows
SCREEN_HALF_ANGLE = np.radians(34.0)  # the windscreen and rear window span pi/2 -+ this
SCREEN_ENDS = ((0.15, BELT_Y), (-0.9, BELT_Y))  # (x of the roof edge, height of the low edge)
GLASS_LIFT = 0.004  # metres: the glass never shares a depth with the paint below it
GLASS_CELL = 0.03  # metres: the panels' cell size along the body


def _theta_at_height(x: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Angle on the +Z upper quarter of the section at x where the body reaches `height`."""
    centre, half_height, _, height_taper = _section(x)
    up = np.clip((height - centre) / (half_height * height_taper), 0.0, 1.0)
    return np.arcsin(up ** (1.0 / SECTION_EXPONENT))


def _roof_crossing(height: float, lo: float, hi: float) -> float:
    """x in [lo, hi] where the roof line crosses `height` (it is monotonic there)."""
    f_lo = float(roof_line(np.array(lo))) - height
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f_mid = float(roof_line(np.array(mid))) - height
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _rows_by_arc_length(x: np.ndarray, low: np.ndarray, high: np.ndarray, rows: int
                        ) -> np.ndarray:
    """(len(x), rows + 1) angles from low to high on each section, evenly spaced along the
    section's curve: rows even in angle would stretch across the tumblehome and the roof's
    edge, and their chords there would sink below the paint."""
    fine = np.linspace(0.0, 1.0, 257)
    theta = low[:, None] + (high - low)[:, None] * fine[None, :]
    points = _section_point(np.repeat(x[:, None], len(fine), axis=1), theta)
    steps = np.linalg.norm(np.diff(points, axis=1), axis=-1)
    arc = np.concatenate([np.zeros((len(x), 1)), np.cumsum(steps, axis=1)], axis=1)
    total = np.where(arc[:, -1] > 0.0, arc[:, -1], 1.0)
    wanted = np.arange(rows + 1) / rows
    return np.stack([np.interp(wanted * total[i], arc[i], theta[i]) for i in range(len(x))])


def _panel(x_range: tuple[float, float], theta_edges, side: float, rows: int) -> geo.MeshData:
    """A glass panel over x in x_range, between the angles theta_edges(x) -> (low, high) of
    the +Z quarter (mirrored to -Z for side -1), `rows` rows round the section, lifted
    GLASS_LIFT along the body's normal."""
    cells = max(int(np.ceil((x_range[1] - x_range[0]) / GLASS_CELL)), 1)
    s = np.arange(cells + 1) / cells
    t = np.arange(rows + 1) / rows
    ss, tt = np.meshgrid(s, t, indexing="ij")
    x = x_range[0] + (x_range[1] - x_range[0]) * ss
    theta = _rows_by_arc_length(x[:, 0], *theta_edges(x[:, 0]), rows)
    if side < 0:
        theta = np.pi - theta
    point = _section_point(x, theta)
    # The body's normal from central differences along x and round the section.
    dx, dt = 1e-5, 1e-5
    along = _section_point(x + dx, theta) - _section_point(x - dx, theta)
    around = _section_point(x, theta + dt) - _section_point(x, theta - dt)
    normal = np.cross(along, around)
    outward = point - np.stack([x, _section(x)[0], np.zeros_like(x)], axis=-1)
    normal *= np.where(np.sum(normal * outward, axis=-1) < 0.0, -1.0, 1.0)[..., None]
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    points = geo._round((point + GLASS_LIFT * normal).reshape(-1, 3), geo.POSITION_DECIMALS)
    normals = geo._unit(normal.reshape(-1, 3))
    st = geo._round(np.stack([ss, tt], axis=-1).reshape(-1, 2), geo.ST_DECIMALS)
    triangles = geo._grid_triangles(cells, rows)
    p0, p1, p2 = (points[triangles[:, k]] for k in range(3))  # the tips of the side windows
    degenerate = (np.all(p0 == p1, axis=1) | np.all(p1 == p2, axis=1)
                  | np.all(p2 == p0, axis=1))
    triangles = triangles[~degenerate]
    faces = geo._face_vectors(points, triangles)
    if np.sum(faces * normals[triangles[:, 0]]) < 0.0:  # counter-clockwise from outside
        triangles = triangles[:, ::-1].copy()
    return geo.MeshData(points, normals, st, triangles)


def glass_panels() -> dict[str, geo.MeshData]:
    """The side windows (in front of and behind the B pillar, on both sides), the windscreen
    and the rear window, by name."""
    rail_height = BELT_Y + ROOF_RAIL
    rear_tip = _roof_crossing(rail_height, -1.55, -0.8)
    front_tip = _roof_crossing(rail_height, 0.05, 0.85)

    def side_edges(x):
        return (_theta_at_height(x, np.full_like(x, BELT_Y)),
                _theta_at_height(x, np.maximum(roof_line(x) - ROOF_RAIL, BELT_Y)))

    def screen_edges(x):
        return (np.full_like(x, np.pi / 2 - SCREEN_HALF_ANGLE),
                np.full_like(x, np.pi / 2 + SCREEN_HALF_ANGLE))

    panels = {}
    for side, name in ((1.0, "left"), (-1.0, "right")):  # +Z is the car's left
        panels[f"rear_{name}"] = _panel((rear_tip, B_PILLAR[0]), side_edges, side, 12)
        panels[f"front_{name}"] = _panel((B_PILLAR[1], front_tip), side_edges, side, 12)
    (screen_top, screen_low), (rear_top, rear_low) = SCREEN_ENDS
    panels["windscreen"] = _panel((screen_top, _roof_crossing(screen_low, 0.05, 0.85)),
                                  screen_edges, 1.0, 28)
    panels["rear_window"] = _panel((_roof_crossing(rear_low, -1.55, -0.8), rear_top),
                                   screen_edges, 1.0, 28)
    return panels


@dataclass
class CarBody:
    mesh: geo.MeshData
    window_faces: np.ndarray  # face indices of the glass
    paint_faces: np.ndarray  # every other face


def car_body(segments: int = 200, sections: int = 112) -> CarBody:
    """The painted body and its glass panels in one mesh, and which faces are which."""
    body = geo.parametric_surface(body_surface, segments, sections, periodic_v=True,
                                  pole_u0=True, pole_u1=True)
    glass = geo.merge(list(glass_panels().values()))
    mesh = geo.merge([body, glass])
    faces = np.arange(mesh.triangle_count, dtype=np.int32)
    return CarBody(mesh, faces[body.triangle_count:], faces[:body.triangle_count])


def tire(segments: int = 72, sides: int = 20) -> geo.MeshData:
    """A tyre around the Z axis: a rounded-rectangle section swept round, centred on the origin."""
    inner = 0.21
    ring_centre = (WHEEL_RADIUS + inner) / 2.0
    half_depth = (WHEEL_RADIUS - inner) / 2.0
    half_width = WHEEL_WIDTH / 2.0
    exponent = 2.0 / 4.0

    def surface(u, v):
        phi, theta = geo.TAU * u, geo.TAU * v
        radial = np.sign(np.cos(theta)) * np.abs(np.cos(theta)) ** exponent
        axial = np.sign(np.sin(theta)) * np.abs(np.sin(theta)) ** exponent
        r = ring_centre + half_depth * radial
        return np.stack([r * np.cos(phi), r * np.sin(phi), half_width * axial], axis=-1)
    return geo.parametric_surface(surface, segments, sides, periodic_u=True, periodic_v=True)


def rim(segments: int = 48, rings: int = 16) -> geo.MeshData:
    """The wheel's rim: a rounded disc inside the tyre, axis Z."""
    disc = geo.superellipsoid((0.215, WHEEL_WIDTH * 0.4, 0.215), 1.0, 0.3, segments, rings)
    return disc.rotated(geo.Y_TO_Z)
