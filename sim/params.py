"""The scene packed into one float64 array for the kernels (numba takes it as a single argument)."""
import math

import numpy as np

K_N, GAMMA_N, K_S, GAMMA_S, MU, RADIUS, MASS, INERTIA, DT, WIDTH, G_X, G_Y, SKIN, MAX_OVERLAP = range(14)
N_PARAMS = 14


def pack(scene) -> np.ndarray:
    """The kernel parameter array of a Scene; gravity is (g sin tilt, -g cos tilt)."""
    p = np.zeros(N_PARAMS)
    tilt = math.radians(scene.tilt_degrees)
    p[K_N], p[GAMMA_N], p[K_S], p[GAMMA_S], p[MU] = scene.k_n, scene.gamma_n, scene.k_s, scene.gamma_s, scene.mu
    p[RADIUS], p[MASS], p[INERTIA], p[DT] = scene.radius, scene.mass, scene.inertia, scene.dt
    p[WIDTH] = scene.box_width
    p[G_X], p[G_Y] = scene.gravity * math.sin(tilt), -scene.gravity * math.cos(tilt)
    p[SKIN], p[MAX_OVERLAP] = scene.skin * scene.diameter, scene.max_overlap * scene.diameter
    return p
