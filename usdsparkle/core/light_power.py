"""A light's power in the irradiance model of docs/model.md, the one copy that the float64
reference, the renderer's packed lights and the light culling read. A local light gives a point
at distance d `E = Le power_factor cos_e / max(d^2, floor_d2)` (cos_e = 1 for point and sphere
lights); a distant light `E = Le power_factor` (its solid angle, 1 for angle 0), a dome the
sparkle `E = Le pi`. `light`: anything with LightData's kind and sizes (scene/types.py)."""
import math


def distant_solid_angle(angle: float) -> float:
    """2 pi (1 - cos(theta / 2)) of a distant light of angular diameter `angle` (degrees), as
    4 pi sin^2(theta / 4), which does not cancel for a small sun."""
    return 4.0 * math.pi * math.sin(math.radians(float(angle)) / 4.0) ** 2


def power_factor(light) -> float:
    """E / Le at d^2 = 1: pi r^2 (point, sphere, disk), w h (rect), see the module docstring."""
    if light.kind in ("point", "sphere", "disk"):
        return math.pi * float(light.radius) ** 2
    if light.kind == "rect":
        return float(light.width) * float(light.height)
    if light.kind == "distant":
        return distant_solid_angle(light.angle) if light.angle > 0 else 1.0
    return math.pi  # dome


def floor_d2(light) -> float:
    """A local light's floor of d^2 (r^2 for spheres, A / pi for rect and disk), else 0."""
    if light.kind in ("point", "sphere"):
        return float(light.radius) ** 2
    return power_factor(light) / math.pi if light.kind in ("rect", "disk") else 0.0
