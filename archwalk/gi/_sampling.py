"""Direction sampling and the direct-sun term shared by the path tracer and the bake."""

from __future__ import annotations

import numpy as np

# Ray origins are lifted this far off the surface along its normal (metres): the caster counts
# hits at distance 0, and 0.1 mm is far below any wall thickness a model has.
SURFACE_OFFSET_M = 1e-4


def orthonormal_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (N, 3) completing unit normals n (N, 3) to a right-handed frame
    (Duff et al., "Building an orthonormal basis, revisited", JCGT 2017)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    u = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, u


def cosine_directions(n: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Unit directions (N, 3) drawn with density cos(theta) / pi about unit normals n (N, 3)."""
    r1 = rng.random(n.shape[0])
    r2 = rng.random(n.shape[0])
    r = np.sqrt(r1)
    phi = 2.0 * np.pi * r2
    t, u = orthonormal_basis(n)
    z = np.sqrt(np.maximum(0.0, 1.0 - r1))
    d = t * (r * np.cos(phi))[:, None] + u * (r * np.sin(phi))[:, None] + n * z[:, None]
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def sphere_fibonacci(count: int) -> np.ndarray:
    """(count, 3) unit directions spread evenly over the sphere (spherical Fibonacci)."""
    i = np.arange(count) + 0.5
    y = 1.0 - 2.0 * i / count
    r = np.sqrt(np.maximum(0.0, 1.0 - y * y))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=1)


def random_rotations(count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3, 3) uniformly random rotation matrices (QR of Gaussian matrices)."""
    q, r = np.linalg.qr(rng.standard_normal((count, 3, 3)))
    q = q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    det = np.linalg.det(q)
    q[:, :, 0] *= det[:, None]
    return q


def direct_sun(caster, points: np.ndarray, normals: np.ndarray, light) -> np.ndarray:
    """(N, 3) sun irradiance (E / pi units) at points (N, 3) with unit normals (N, 3) facing the
    side being lit: ``sun_radiance * max(n.l, 0)`` where the ray towards the sun is free."""
    out = np.zeros((points.shape[0], 3))
    if not np.any(light.sun_radiance > 0.0) or points.shape[0] == 0:
        return out
    cos = normals @ light.sun_dir
    lit = np.flatnonzero(cos > 0.0)
    if lit.size == 0:
        return out
    origins = points[lit] + normals[lit] * SURFACE_OFFSET_M
    dirs = np.ascontiguousarray(np.broadcast_to(light.sun_dir, origins.shape))
    blocked = caster.occluded_batch(origins, dirs)
    free = lit[~blocked]
    out[free] = cos[free, None] * light.sun_radiance[None, :]
    return out
