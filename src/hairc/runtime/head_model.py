"""The built-in head's model: an implicit solid (a signed distance of smooth unions of
ellipsoids, a round-cone nose, carved eye sockets with lidded eyes, lips, ears and a neck) and
the mesh made from it:
1. every vertex of a cube-sphere (conformally warped to be denser at the face) moves out along its
   ray from a point inside the skull to the outermost surface crossing (the radial hull);
2. a few rounds of tangential Laplacian smoothing, each followed by Newton projection back onto
   the surface, remove the hull's stair-steps where the surface turns away from the rays.
Both steps move vertices and keep the sphere's connectivity, so the head is closed and
consistently outward-wound by construction.

The mesh ships with hairc (`SHIPPED`, 0.7 MB), so that no process compiles this module's
kernels (about 15 s on a fresh machine) to build it: `head.builtin_head` reads it whenever it
was made from this very source (`model_digest`), and builds the head otherwise. After a change
here, write it again:

    python -m hairc.runtime.head_model --write
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import tempfile
from pathlib import Path

import numpy as np
from numba import njit, prange

from hairc.runtime.mesh import TriangleMesh

SHIPPED = Path(__file__).with_name("builtin_head.npz")

# ---------------------------------------------------------------- the model
_GRID = 64  # cube-sphere cells per cube face edge: 6 * 64 * 64 * 2 = 49,152 triangles
_RAY_CENTRE = (0.0, -0.025, -0.005)  # inside the skull, where the head is nearly star-shaped
_MARCH_STEP = 0.001  # metres; thinner than every feature (the ears are ~2 cm thick)
_RELAX_ITERATIONS = 30  # tangential smoothing + projection onto the surface
_MAX_SNAP = 0.004  # metres: vertices farther off the surface (webs over pockets) stay put
_EAR_TILT = math.radians(12.0)  # the top of each ear leans back
_EAR_FLARE = math.radians(6.0)  # the back edge of each ear stands off the head a little
_FACE_ZOOM = 1.5  # conformal warp of the cube-sphere: 1.5^2 x more vertices at the face


@njit(cache=True, inline="always")
def _ell(px, py, pz, cx, cy, cz, rx, ry, rz):
    """Approximate signed distance to an axis-aligned ellipsoid (exact on its surface)."""
    qx = (px - cx) / rx
    qy = (py - cy) / ry
    qz = (pz - cz) / rz
    k0 = math.sqrt(qx * qx + qy * qy + qz * qz)
    k1 = math.sqrt((qx / rx) ** 2 + (qy / ry) ** 2 + (qz / rz) ** 2)
    return k0 * (k0 - 1.0) / max(k1, 1e-12)


@njit(cache=True, inline="always")
def _smin(a, b, k):
    """Polynomial smooth minimum: a union blended over about k metres."""
    h = min(max(0.5 + 0.5 * (b - a) / k, 0.0), 1.0)
    return b + (a - b) * h - k * h * (1.0 - h)


@njit(cache=True, inline="always")
def _smax(a, b, k):
    return -_smin(-a, -b, k)


@njit(cache=True, inline="always")
def _smoothstep(e0, e1, x):
    t = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


@njit(cache=True, inline="always")
def _round_cone(px, py, pz, ax, ay, az, bx, by, bz, ra, rb):
    """Distance to the segment a-b with a radius varying linearly from ra to rb."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    t = ((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / (ux * ux + uy * uy + uz * uz)
    t = min(max(t, 0.0), 1.0)
    dx, dy, dz = px - ax - t * ux, py - ay - t * uy, pz - az - t * uz
    return math.sqrt(dx * dx + dy * dy + dz * dz) - (ra + (rb - ra) * t)


@njit(cache=True)
def _ear_frame(px, py, pz, side):
    """A point in the frame of the ear on `side` (+1 the character's left): its centre at the
    origin, x out of the head, its top leaning back and its back edge flared out."""
    qx = side * (px - side * 0.073)
    qy = py + 0.040
    qz = pz + 0.014
    c, s = math.cos(_EAR_TILT), math.sin(_EAR_TILT)
    y = c * qy + s * qz
    z = -s * qy + c * qz
    c, s = math.cos(_EAR_FLARE), math.sin(_EAR_FLARE)
    x = c * qx + s * z
    z = -s * qx + c * z
    return x, y, z


@njit(cache=True)
def _ear(px, py, pz, side):
    x, y, z = _ear_frame(px, py, pz, side)
    shell = _ell(x, y, z, 0.003, 0.0, 0.0, 0.0095, 0.030, 0.018)
    concha = _ell(x, y, z, 0.012, -0.004, 0.002, 0.0055, 0.013, 0.008)
    return _smax(shell, -concha, 0.003)


@njit(cache=True)
def _skull(px, py, pz):
    """Cranium, forehead, jaw and chin."""
    # Cranium: an egg, narrower at the temples than over the parietal bones.
    taper = 1.0 - 0.09 * _smoothstep(-0.02, 0.09, pz) * _smoothstep(0.06, -0.03, py)
    d = _ell(px / taper, py, pz, 0.0, 0.0, -0.008, 0.074, 0.088, 0.098)
    d = _smin(d, _ell(px, py, pz, 0.0, 0.022, 0.028, 0.064, 0.062, 0.062), 0.01)  # forehead
    # Lower face: a jaw that narrows towards the chin.
    narrow = 1.0 - 0.22 * _smoothstep(-0.07, -0.14, py) * _smoothstep(-0.04, 0.06, pz)
    jaw = _ell(px / narrow, py, pz, 0.0, -0.080, 0.024, 0.058, 0.066, 0.066)
    d = _smin(d, jaw, 0.02)
    return _smin(d, _ell(px, py, pz, 0.0, -0.133, 0.064, 0.025, 0.015, 0.016), 0.02)  # chin


@njit(cache=True)
def _face(px, py, pz, d):
    """The features of the face, added to (or carved from) the skull's distance d."""
    for side in (-1.0, 1.0):
        cheek = _ell(px, py, pz, side * 0.049, -0.040, 0.040, 0.014, 0.011, 0.020)
        d = _smin(d, cheek, 0.014)
    d = _smin(d, _ell(px, py, pz, 0.0, -0.008, 0.077, 0.047, 0.0095, 0.013), 0.012)  # brow
    for side in (-1.0, 1.0):
        ex = side * 0.032
        # The socket, the eyeball in it, then the lids: a shell over the ball with a slit.
        d = _smax(d, -_ell(px, py, pz, ex, -0.027, 0.095, 0.018, 0.012, 0.012), 0.006)
        ball = _ell(px, py, pz, ex, -0.028, 0.070, 0.012, 0.012, 0.012)
        lids = _ell(px, py, pz, ex, -0.0275, 0.0705, 0.0145, 0.0125, 0.0128)
        slit = _ell(px, py, pz, ex + side * 0.001, -0.0285, 0.085, 0.0125, 0.0035, 0.006)
        d = _smin(d, _smin(ball, _smax(lids, -slit, 0.0015), 0.001), 0.004)
    # Nose: a round cone from the bridge to the tip, with the wings of the nostrils.
    nose = _round_cone(px, py, pz, 0.0, -0.021, 0.087, 0.0, -0.060, 0.106, 0.0052, 0.0092)
    d = _smin(d, nose, 0.008)
    for side in (-1.0, 1.0):
        wing = _ell(px, py, pz, side * 0.0105, -0.066, 0.096, 0.0080, 0.0066, 0.0085)
        d = _smin(d, wing, 0.008)
    # Lips, with the line of the mouth between them.
    d = _smin(d, _ell(px, py, pz, 0.0, -0.088, 0.089, 0.022, 0.0068, 0.0090), 0.007)
    d = _smin(d, _ell(px, py, pz, 0.0, -0.1020, 0.086, 0.019, 0.0070, 0.0090), 0.007)
    return _smax(d, -_ell(px, py, pz, 0.0, -0.0952, 0.098, 0.020, 0.0016, 0.009), 0.002)


@njit(cache=True)
def _neck(px, py, pz):
    """An elliptic cylinder with a rounded lower rim; it ends inside the skull."""
    rim = 0.015
    radial = math.hypot(px / 0.049, (pz + 0.028) / 0.053) * 0.051 - 0.051
    below = -0.215 - py + rim
    neck = math.hypot(max(radial + rim, 0.0), below) - rim if below > 0.0 else radial
    return max(neck, py)


@njit(cache=True)
def _head_sdf(px, py, pz):
    """Signed distance (approximate, negative inside) of the procedural head, metres.
    Feature groups are skipped where their bounding sphere is farther than their blend."""
    d = _skull(px, py, pz)
    if (px * px + (py + 0.055) ** 2 + (pz - 0.07) ** 2) < 0.105**2:
        d = _face(px, py, pz, d)
    for side in (-1.0, 1.0):
        if ((px - side * 0.075) ** 2 + (py + 0.04) ** 2 + (pz + 0.014) ** 2) < 0.05**2:
            d = _smin(d, _ear(px, py, pz, side), 0.009)
    if py < 0.03:
        d = _smin(d, _neck(px, py, pz), 0.018)
    return d


@njit(cache=True)
def _gradient(px, py, pz, f):
    """Forward-difference gradient of the SDF, given f = sdf(p)."""
    h = 1e-5
    gx = (_head_sdf(px + h, py, pz) - f) / h
    gy = (_head_sdf(px, py + h, pz) - f) / h
    gz = (_head_sdf(px, py, pz + h) - f) / h
    return gx, gy, gz


@njit(cache=True, parallel=True)
def _radial_hull(directions, cx, cy, cz, bounds, step):
    """Distance from c to the outermost zero of the SDF along each direction: march in from
    the far side of the bounding spheres (sphere tracing at 0.5 of the distance, at least
    `step`, at most 2 mm) until inside, then bisect."""
    n = directions.shape[0]
    out = np.empty(n)
    for i in prange(n):
        dx, dy, dz = directions[i, 0], directions[i, 1], directions[i, 2]
        t_far = 0.0
        for b in range(bounds.shape[0]):
            ox, oy, oz = cx - bounds[b, 0], cy - bounds[b, 1], cz - bounds[b, 2]
            half = dx * ox + dy * oy + dz * oz
            disc = half * half - (ox * ox + oy * oy + oz * oz - bounds[b, 3] ** 2)
            if disc > 0.0:
                t_far = max(t_far, -half + math.sqrt(disc))
        hi = t_far
        lo = 0.0
        t = t_far
        while t > 0.0:
            f = _head_sdf(cx + t * dx, cy + t * dy, cz + t * dz)
            if f <= 0.0:
                lo = t
                break
            hi = t
            t -= min(max(0.5 * f, step), 0.002)
        for _ in range(20):  # to a nanometre
            mid = 0.5 * (lo + hi)
            if _head_sdf(cx + mid * dx, cy + mid * dy, cz + mid * dz) <= 0.0:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)
    return out


# Spheres (centre, radius) that hold the whole solid, for starting the march close to it.
_BOUNDS = np.array(
    [
        [0.0, 0.0, -0.008, 0.102],
        [0.0, -0.07, 0.05, 0.085],
        [0.0, -0.04, 0.0, 0.1],
        [0.0, -0.16, -0.024, 0.085],
    ]
)


@njit(cache=True, parallel=True)
def _relax(vertices, nbr_start, nbr, iterations, max_snap):
    """Tangential Laplacian smoothing, then projection onto the zero set (Newton steps, to a
    micrometre) of every vertex within max_snap of the surface: removes the stair-steps of the
    radial hull. The tangent plane is that of the vertex's last projection."""
    n = vertices.shape[0]
    v = vertices.copy()
    nxt = np.empty_like(v)
    grad = np.empty_like(v)
    for i in prange(n):
        f = _head_sdf(v[i, 0], v[i, 1], v[i, 2])
        gx, gy, gz = _gradient(v[i, 0], v[i, 1], v[i, 2], f)
        grad[i, 0], grad[i, 1], grad[i, 2] = gx, gy, gz
    for _ in range(iterations):
        for i in prange(n):
            ax = 0.0
            ay = 0.0
            az = 0.0
            k = nbr_start[i + 1] - nbr_start[i]
            for j in range(nbr_start[i], nbr_start[i + 1]):
                ax += v[nbr[j], 0]
                ay += v[nbr[j], 1]
                az += v[nbr[j], 2]
            lx = ax / k - v[i, 0]
            ly = ay / k - v[i, 1]
            lz = az / k - v[i, 2]
            gx, gy, gz = grad[i, 0], grad[i, 1], grad[i, 2]
            g2 = gx * gx + gy * gy + gz * gz
            if g2 > 1e-12:
                dot = (lx * gx + ly * gy + lz * gz) / g2
                lx -= dot * gx
                ly -= dot * gy
                lz -= dot * gz
            px = v[i, 0] + 0.5 * lx
            py = v[i, 1] + 0.5 * ly
            pz = v[i, 2] + 0.5 * lz
            for _newton in range(2):
                f = _head_sdf(px, py, pz)
                if abs(f) > max_snap or abs(f) < 1e-6:
                    break
                gx, gy, gz = _gradient(px, py, pz, f)
                g2 = gx * gx + gy * gy + gz * gz
                if g2 < 1e-12:
                    break
                px -= f * gx / g2
                py -= f * gy / g2
                pz -= f * gz / g2
            nxt[i, 0] = px
            nxt[i, 1] = py
            nxt[i, 2] = pz
            grad[i, 0], grad[i, 1], grad[i, 2] = gx, gy, gz
        v[:] = nxt
    return v


def _cube_sphere(n: int, zoom: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """An equal-angle cube-sphere, warped conformally to be `zoom`^2 times denser towards +Z:
    unit directions (V, 3) and outward triangles (F, 3)."""
    a = np.tan(np.linspace(-math.pi / 4.0, math.pi / 4.0, n + 1))
    u, v = np.meshgrid(a, a, indexing="ij")
    one = np.ones_like(u)
    blocks = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            coords = [u, u, u]
            coords[axis] = sign * one
            others = [k for k in range(3) if k != axis]
            coords[others[0]] = u
            coords[others[1]] = v
            blocks.append(np.stack(coords, axis=-1).reshape(-1, 3))
    points = np.concatenate(blocks)
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    if zoom != 1.0:  # stereographic projection from -Z, scale by 1/zoom, back: conformal
        back = points[:, 2] < -1.0 + 1e-12  # the -Z pole maps to itself
        w = points[:, :2] / np.where(back, 1.0, 1.0 + points[:, 2])[:, None] / zoom
        w2 = np.sum(w * w, axis=1, keepdims=True)
        warped = np.concatenate([2.0 * w, 1.0 - w2], axis=1) / (1.0 + w2)
        points = np.where(back[:, None], points, warped)
    keys = np.round(points * 1e9).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(first)  # vertices in order of first appearance (deterministic)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    directions = points[first[order]]
    grid = np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)
    quads = np.stack([grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]], axis=-1).reshape(
        -1, 4
    )
    faces = []
    for block in range(6):
        q = quads + block * (n + 1) * (n + 1)
        # Split each quad along the diagonal that is shorter on the sphere.
        d02 = np.einsum("ij,ij->i", points[q[:, 0]], points[q[:, 2]])
        d13 = np.einsum("ij,ij->i", points[q[:, 1]], points[q[:, 3]])
        split = (d02 >= d13)[:, None]
        t1 = np.where(split, q[:, [0, 1, 2]], q[:, [0, 1, 3]])
        t2 = np.where(split, q[:, [0, 2, 3]], q[:, [1, 2, 3]])
        faces.append(np.concatenate([t1, t2]))
    tri = rank[inverse[np.concatenate(faces)]]
    d = directions
    normal = np.cross(d[tri[:, 1]] - d[tri[:, 0]], d[tri[:, 2]] - d[tri[:, 0]])
    flip = np.einsum("ij,ij->i", normal, d[tri].sum(axis=1)) < 0.0
    tri[flip] = tri[flip][:, [0, 2, 1]]  # every triangle outward
    return directions, tri.astype(np.int32)


def _neighbours(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertex adjacency as CSR (start (n+1,), neighbour ids), from the edges of the faces."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    e = np.concatenate([e, e[:, ::-1]])
    e = np.unique(e[:, 0] * n + e[:, 1])
    src, dst = e // n, e % n
    start = np.zeros(n + 1, dtype=np.int64)
    np.add.at(start, src + 1, 1)
    return np.cumsum(start), dst


# The hairline (§2's scalp, where hair may grow): the lowest height of the scalp at each
# |azimuth| about the skull centre, piecewise linear; the ears are cut out of it.
_HAIRLINE_AZ = np.radians([0.0, 30.0, 55.0, 68.0, 78.0, 84.0, 92.0, 120.0, 150.0, 165.0, 180.0])
_HAIRLINE_Y = np.array(
    [0.047, 0.042, 0.020, -0.002, -0.022, -0.045, -0.010, -0.040, -0.075, -0.085, -0.088]
)


@njit(cache=True)
def _ear_distance(points):
    """Distance (approximate) from each point to the nearer ear's shell."""
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        best = np.inf
        for side in (-1.0, 1.0):
            x, y, z = _ear_frame(points[i, 0], points[i, 1], points[i, 2], side)
            best = min(best, _ell(x, y, z, 0.003, 0.0, 0.0, 0.0095, 0.030, 0.018))
        out[i] = best
    return out


def _scalp_mask(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    centroid = vertices[faces].mean(axis=1)
    az = np.abs(np.arctan2(centroid[:, 0], centroid[:, 2]))
    above = centroid[:, 1] >= np.interp(az, _HAIRLINE_AZ, _HAIRLINE_Y)
    return above & (_ear_distance(centroid) > 0.006)


def build_builtin_head() -> TriangleMesh:
    """The built-in head built from its definition (`builtin_head` caches it)."""
    directions, faces = _cube_sphere(_GRID, _FACE_ZOOM)
    c = _RAY_CENTRE
    radius = _radial_hull(directions, c[0], c[1], c[2], _BOUNDS, _MARCH_STEP)
    vertices = np.asarray(c) + radius[:, None] * directions
    start, nbr = _neighbours(faces, vertices.shape[0])
    vertices = _relax(vertices, start, nbr, _RELAX_ITERATIONS, _MAX_SNAP)
    scalp = _scalp_mask(vertices, faces)
    for part in (vertices, faces, scalp):
        part.flags.writeable = False
    return TriangleMesh(vertices=vertices, faces=faces, scalp=scalp)


def model_digest() -> str:
    """A digest of this module's source: the shipped mesh is the model's when they agree."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:32]


def write_shipped(path: Path = SHIPPED) -> TriangleMesh:
    """Build the head and write it, with the model's digest, to `path` (atomically)."""
    mesh = build_builtin_head()
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(
                f, vertices=mesh.vertices, faces=mesh.faces, scalp=mesh.scalp,
                model=np.array(model_digest()),
            )  # fmt: skip
        os.chmod(tmp, 0o644)  # package data: readable by all, as the sources are
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return mesh


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m hairc.runtime.head_model",
        description="Build the built-in head from its model and ship it (`SHIPPED`).",
    )
    ap.add_argument("--write", action="store_true", help=f"write {SHIPPED.name}")
    args = ap.parse_args(argv)
    if not args.write:
        ap.print_help()
        return 2
    mesh = write_shipped()
    print(f"wrote {SHIPPED} ({mesh.faces.shape[0]} triangles, model {model_digest()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
