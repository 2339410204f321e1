"""A picture of the map as an RGB array (numpy only): what render() returns
with render_mode="rgb_array".

Seen from above, north up: each UAV's footprint (the main lobe on the
ground, radius z tan(theta_B)) as a light disc of its colour, the users as
dots of their serving node's colour (grey: the GBS), the GBS as a black
square, a live UAV as a square of its colour, a failed one as a black X.
"""
import numpy as np

# Distinct colours for up to 10 UAVs, then again (tab10, without its grey).
PALETTE = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40],
                    [148, 103, 189], [140, 86, 75], [227, 119, 194], [188, 189, 34],
                    [23, 190, 207], [57, 59, 121]], np.uint8)
GBS_GREY = np.array([127, 127, 127], np.uint8)
BLACK = np.array([0, 0, 0], np.uint8)


def uav_colour(k):
    return PALETTE[k % len(PALETTE)]


def render_map(m, size_px=400):
    """The map `m` (tagenv._core.Env.map()) as a [size_px, size_px, 3] uint8 array."""
    image = np.full((size_px, size_px, 3), 255, np.uint8)
    scale = size_px / m["area_size_m"]
    rows, cols = np.mgrid[0:size_px, 0:size_px]
    # Pixel centres in metres: x along columns, y up (row 0 is the north edge).
    x_m = (cols + 0.5) / scale
    y_m = (size_px - rows - 0.5) / scale

    uavs, alive = np.asarray(m["uav_xyz_m"]), np.asarray(m["alive"])
    tan_b = np.tan(np.radians(m["half_beamwidth_deg"]))
    for k in np.flatnonzero(alive):
        x, y, z = uavs[k]
        disc = (x_m - x) ** 2 + (y_m - y) ** 2 <= (z * tan_b) ** 2
        tint = (255 - (255 - uav_colour(k).astype(np.int32)) * 0.25).astype(np.uint8)
        image[disc] = np.minimum(image[disc], tint)

    def pixel(x, y):
        return (int(np.clip(size_px - y * scale, 0, size_px - 1)),
                int(np.clip(x * scale, 0, size_px - 1)))

    def square(x, y, half, colour):
        r, c = pixel(x, y)
        image[max(r - half, 0):r + half + 1, max(c - half, 0):c + half + 1] = colour

    for (x, y), node in zip(np.asarray(m["users_xy_m"]), np.asarray(m["serving_node"])):
        square(x, y, 1, GBS_GREY if node <= 0 else uav_colour(node - 1))
    square(*m["gbs_xy_m"], 4, BLACK)
    for k, (x, y, _) in enumerate(uavs):
        if alive[k]:
            square(x, y, 4, uav_colour(k))
        else:
            r, c = pixel(x, y)
            for d in range(-5, 6):
                for rr, cc in ((r + d, c + d), (r + d, c - d)):
                    if 0 <= rr < size_px and 0 <= cc < size_px:
                        image[rr, cc] = BLACK
    return image
