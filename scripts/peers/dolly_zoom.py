"""Random dolly-zoom cameras for the peers, drawn like the default recipe's (standard library only,
so Blender's Python can import it too).

FoV in [10, 140] deg; the fill phi = R / (r tan(fov/2)) in [0.35, 1.5] fixes the distance r, redrawn
until r lies in [0.5, 10] m; azimuth [-180, 180] deg, elevation [-20, 40] deg, roll within 10 deg,
look-at offset within 0.1 m per axis. All angles are returned in radians.
"""

import math
from dataclasses import dataclass


@dataclass
class DollyZoomCamera:
    fov: float
    distance: float
    azimuth: float
    elevation: float
    roll: float
    look_at_offset: tuple

    def direction(self):
        """Unit vector from the look-at point to the camera, y up, azimuth 0 on +z."""
        return (
            math.cos(self.elevation) * math.sin(self.azimuth),
            math.sin(self.elevation),
            math.cos(self.elevation) * math.cos(self.azimuth),
        )


def draw_camera(rng, radius):
    """One camera from `rng` (a random.Random) for a body of half-height `radius` metres."""
    while True:
        fov = math.radians(rng.uniform(10.0, 140.0))
        distance = radius / (rng.uniform(0.35, 1.5) * math.tan(fov / 2))
        if 0.5 <= distance <= 10.0:
            break
    return DollyZoomCamera(
        fov=fov,
        distance=distance,
        azimuth=math.radians(rng.uniform(-180.0, 180.0)),
        elevation=math.radians(rng.uniform(-20.0, 40.0)),
        roll=math.radians(rng.uniform(-10.0, 10.0)),
        look_at_offset=tuple(rng.uniform(-0.1, 0.1) for _ in range(3)),
    )
