"""The head the hair grows on (§1.1: "the input ... is a polygonal model of a head including the
scalp and face"): a built-in procedural head, and loaders for OBJ, glTF and GLB meshes.

The built-in head is made from an implicit solid (a signed distance of smooth unions of
ellipsoids, a round-cone nose, carved eye sockets with lidded eyes, lips, ears and a neck):
1. every vertex of a cube-sphere (conformally warped to be denser at the face) moves out along its
   ray from a point inside the skull to the outermost surface crossing (the radial hull);
2. a few rounds of tangential Laplacian smoothing, each followed by Newton projection back onto
   the surface, remove the hull's stair-steps where the surface turns away from the rays.
Both steps move vertices and keep the sphere's connectivity, so the head is closed and
consistently outward-wound by construction.
"""

from __future__ import annotations

import contextlib
import functools
import math
import zipfile
from array import array
from pathlib import Path

import numpy as np
from numba import njit, prange

from hairc import ir
from hairc.errors import BudgetError, InputError
from hairc.files import input_problem, read_bytes
from hairc.runtime.mesh import TriangleMesh

MAX_TRIANGLES = 5_000_000  # a head mesh larger than this is refused (BudgetError)
_CORRUPT = "the file looks truncated or corrupt: export the head mesh again"

# ---------------------------------------------------------------- the built-in head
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


@functools.lru_cache(maxsize=1)
def builtin_head() -> TriangleMesh:
    """The built-in procedural head: metres, cranium centred near the origin, Y up, face +Z.

    About 14.8 cm wide, 19.5 cm deep (forehead to occiput), 23.7 cm chin to crown; cranium,
    forehead, brow ridge, eye sockets with eyes, nose, lips, cheekbones, jaw and chin, ears
    and a neck; closed and outward-wound, 49,152 triangles. `scalp` marks the faces above the
    hairline: above the forehead and temples, above and behind the ears, down to the nape.
    Pure and deterministic, so cached: in the process, and on disk (`_head_cache`, keyed by
    this module's source: building it takes about 0.6 s, reading it back a few ms); the
    arrays are read-only."""
    cached = _read_cached_head()
    if cached is not None:
        return cached
    mesh = build_builtin_head()
    _write_cached_head(mesh)
    return mesh


def _head_cache() -> Path:
    """The built-in head's file in the kernel cache's folder, named by a digest of the code
    that builds it (this module and the mesh type): a change to either builds it anew."""
    import hashlib

    from hairc.runtime.jit import cache_root
    from hairc.runtime.mesh import __file__ as mesh_file

    digest = hashlib.sha256()
    for source in (__file__, mesh_file):
        digest.update(Path(source).read_bytes())
    digest.update(np.__version__.encode())
    return cache_root() / f"builtin-head-{digest.hexdigest()[:20]}.npz"


def _read_cached_head() -> TriangleMesh | None:
    """The cached built-in head, or None when there is none or it is not whole (a torn or
    foreign file is ignored, and written again)."""
    try:
        with np.load(_head_cache(), allow_pickle=False) as data:
            vertices, faces, scalp = data["vertices"], data["faces"], data["scalp"]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    whole = (
        vertices.ndim == 2 and vertices.shape[1] == 3 and vertices.dtype == np.float64
        and faces.ndim == 2 and faces.shape[1] == 3 and faces.dtype == np.int32
        and scalp.shape == (faces.shape[0],) and scalp.dtype == np.bool_
        and faces.size > 0 and int(faces.min()) >= 0 and int(faces.max()) < vertices.shape[0]
        and bool(np.all(np.isfinite(vertices)))
    )  # fmt: skip
    if not whole:
        return None
    for part in (vertices, faces, scalp):
        part.flags.writeable = False
    return TriangleMesh(vertices=vertices, faces=faces, scalp=scalp)


def _write_cached_head(mesh: TriangleMesh) -> None:
    """Store the head for the next process (atomically; a cache that cannot be written is
    only slower), and remove the heads earlier versions of this code stored."""
    import os
    import tempfile

    target = _head_cache()
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".npz.tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, vertices=mesh.vertices, faces=mesh.faces, scalp=mesh.scalp)
        os.replace(tmp, target)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        return
    for stale in target.parent.glob("builtin-head-*.npz"):  # earlier versions' heads
        if stale != target:
            with contextlib.suppress(OSError):
                stale.unlink()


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


# ---------------------------------------------------------------- transforms
def _matrix(transform: ir.Mat4) -> np.ndarray:
    m = np.asarray(transform, dtype=np.float64)
    if m.shape != (16,) or not np.all(np.isfinite(m)):
        raise InputError(
            "a head transform must be 16 finite numbers",
            hint="give a 4x4 row-major local-to-world matrix",
        )
    return m.reshape(4, 4)


def _apply(
    vertices: np.ndarray, faces: np.ndarray, linear: np.ndarray, offset: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """world = linear @ v + offset; a mirroring map keeps the faces outward by swapping winding."""
    out = vertices @ linear.T + offset
    if np.linalg.det(linear) < 0.0:
        faces = faces[:, [0, 2, 1]]
    return out, np.ascontiguousarray(faces, dtype=np.int32)


def _transformed(mesh: TriangleMesh, transform: ir.Mat4, scale: float = 1.0) -> TriangleMesh:
    m = _matrix(transform)
    vertices, faces = _apply(mesh.vertices, mesh.faces, m[:3, :3] * scale, m[:3, 3])
    return TriangleMesh(vertices=vertices, faces=faces, scalp=mesh.scalp)


# ---------------------------------------------------------------- OBJ
def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and fan-triangulated faces of a Wavefront OBJ (positions only)."""
    text = read_bytes(path, "head mesh").decode("utf-8", errors="replace")
    coords = array("d")
    tris = array("q")
    count = 0
    for number, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        tag = tokens[0]
        if tag == "v":
            if len(tokens) < 4:
                raise InputError(
                    f"line {number}: a vertex needs 3 coordinates, found {len(tokens) - 1}",
                    hint="write 'v x y z'",
                    path=str(path),
                )
            try:
                coords.extend((float(tokens[1]), float(tokens[2]), float(tokens[3])))
            except ValueError:
                raise InputError(
                    f"line {number}: a vertex coordinate is not a number",
                    hint="write 'v x y z'",
                    path=str(path),
                ) from None
            count += 1
        elif tag == "f":
            if len(tokens) < 4:
                raise InputError(
                    f"line {number}: a face needs at least 3 vertices, found {len(tokens) - 1}",
                    hint="write 'f i j k ...' with 1-based vertex indices",
                    path=str(path),
                )
            resolved = []
            for token in tokens[1:]:
                try:
                    k = int(token.partition("/")[0])
                except ValueError:
                    raise InputError(
                        f"line {number}: face index {token!r} is not an integer",
                        hint="face tokens are v, v/vt, v//vn or v/vt/vn with integer indices",
                        path=str(path),
                    ) from None
                r = k - 1 if k > 0 else count + k  # negative: relative to the vertices so far
                if k == 0 or r < 0 or r >= count:
                    raise InputError(
                        f"line {number}: face index {k} is out of range "
                        f"({count} vertices defined so far)",
                        hint="OBJ indices start at 1; negative ones count back from the last",
                        path=str(path),
                    )
                resolved.append(r)
            first = resolved[0]
            for j in range(1, len(resolved) - 1):  # fan triangulation
                tris.extend((first, resolved[j], resolved[j + 1]))
            if len(tris) > 3 * MAX_TRIANGLES:
                raise BudgetError(
                    f"the head mesh has more than {MAX_TRIANGLES:,} triangles",
                    hint="decimate the mesh",
                    path=str(path),
                )
        # comments, o, g, s, usemtl, mtllib, vt, vn, l, p: not needed for the head's shape
    vertices = np.frombuffer(coords, dtype=np.float64).reshape(-1, 3).copy()
    faces = np.frombuffer(tris, dtype=np.int64).reshape(-1, 3).copy()
    return vertices, faces


# ---------------------------------------------------------------- glTF / GLB
def _read_gltf(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """All TRIANGLES primitives of the default scene, node transforms applied."""
    try:
        return _read_gltf_unchecked(path)
    except (TypeError, ValueError, AttributeError, IndexError, KeyError) as exc:
        raise InputError(
            f"malformed glTF content: {exc}",
            hint="check that it is valid glTF 2.0 (.gltf JSON or .glb binary)",
            path=str(path),
        ) from None


def _read_gltf_unchecked(path: Path) -> tuple[np.ndarray, np.ndarray]:
    # here: pygltflib costs 40-70 ms of every process's start-up, and only glTF heads need it
    import pygltflib

    from hairc.runtime.formats.gltf_lines import accessor, node_matrix

    try:
        gltf = pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises many kinds on malformed input
        raise InputError(
            f"cannot read the glTF file: {exc}",
            hint="check that it is valid glTF 2.0 (.gltf JSON or .glb binary)",
            path=str(path),
        ) from None
    if gltf is None:
        raise InputError("cannot read the glTF file", hint=_CORRUPT, path=str(path))
    buffers: dict[int, bytes] = {}
    nodes = gltf.nodes or []
    if gltf.scenes:
        scene = gltf.scenes[gltf.scene or 0] if (gltf.scene or 0) < len(gltf.scenes) else None
        if scene is None:
            raise InputError(
                f"glTF default scene {gltf.scene} does not exist", hint=_CORRUPT, path=str(path)
            )
        roots = list(scene.nodes or [])
    else:
        children = {c for n in nodes for c in (n.children or [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    all_vertices: list[np.ndarray] = []
    all_faces: list[np.ndarray] = []
    total_v = 0
    total_f = 0
    stack = [(i, np.eye(4), 0) for i in reversed(roots)]
    while stack:
        index, parent, depth = stack.pop()
        if depth > 256 or not 0 <= index < len(nodes):
            raise InputError(
                f"glTF node {index} is missing or nested too deep", hint=_CORRUPT, path=str(path)
            )
        node = nodes[index]
        world = parent @ node_matrix(node)
        for child in reversed(node.children or []):
            stack.append((child, world, depth + 1))
        if node.mesh is None:
            continue
        if not 0 <= node.mesh < len(gltf.meshes):
            raise InputError(
                f"glTF node {index} names a missing mesh", hint=_CORRUPT, path=str(path)
            )
        for prim in gltf.meshes[node.mesh].primitives:
            if (prim.mode if prim.mode is not None else 4) != 4:
                continue  # points, lines and strips are not a surface
            if prim.attributes.POSITION is None:
                continue
            pos = accessor(gltf, buffers, prim.attributes.POSITION, path, str(path))
            if pos.shape[1] != 3:
                raise InputError("glTF POSITION must be VEC3", hint=_CORRUPT, path=str(path))
            if prim.indices is not None:
                idx = accessor(gltf, buffers, prim.indices, path, str(path)).reshape(-1)
            else:
                idx = np.arange(pos.shape[0], dtype=np.int64)
            if idx.size % 3:
                raise InputError(
                    "a glTF TRIANGLES primitive has an index count not divisible by 3",
                    hint=_CORRUPT,
                    path=str(path),
                )
            if idx.size and (idx.min() < 0 or idx.max() >= pos.shape[0]):
                raise InputError("a glTF index is out of range", hint=_CORRUPT, path=str(path))
            total_f += idx.size // 3
            if total_f > MAX_TRIANGLES:
                raise BudgetError(
                    f"the head mesh has more than {MAX_TRIANGLES:,} triangles",
                    hint="decimate the mesh",
                    path=str(path),
                )
            v, f = _apply(pos, idx.reshape(-1, 3), world[:3, :3], world[:3, 3])
            all_vertices.append(v)
            all_faces.append(f.astype(np.int64) + total_v)
            total_v += v.shape[0]
    if not all_faces:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(all_vertices), np.concatenate(all_faces)


# ---------------------------------------------------------------- loading
_READERS = {".obj": _read_obj, ".gltf": _read_gltf, ".glb": _read_gltf}


def load_head(head: ir.Head) -> TriangleMesh:
    """The head mesh of a style in world coordinates (metres).

    BuiltinHead: `builtin_head()` under its transform. MeshHead: an OBJ, glTF or GLB file,
    times `scale` (metres per file unit), then `transform` (row-major local -> world, applied
    as world = M[:3, :3] @ p + M[:3, 3]). Raises InputError for a missing, unknown or malformed
    file, BudgetError beyond MAX_TRIANGLES triangles."""
    if isinstance(head, ir.BuiltinHead):
        return _transformed(builtin_head(), head.transform)
    path = Path(head.path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(
            f"unknown head mesh format {path.suffix or '(no extension)'!r}",
            hint="use a .obj, .gltf or .glb file",
            path=str(path),
        )
    problem = input_problem(path)
    if problem is not None:
        raise InputError(
            f"the head mesh file {problem}",
            hint="paths are relative to the script's folder",
            path=str(path),
        )
    if not (math.isfinite(head.scale) and head.scale > 0.0):
        raise InputError(
            f"the head scale must be a positive number, got {head.scale}",
            hint="scale is metres per file unit (centimetres: 0.01)",
            path=str(path),
        )
    vertices, faces = reader(path)
    if faces.shape[0] == 0:
        raise InputError(
            "the head mesh has no triangles",
            hint="export the head as a triangle or polygon mesh",
            path=str(path),
        )
    if not np.all(np.isfinite(vertices)):
        raise InputError(
            "the head mesh has a non-finite vertex coordinate", hint=_CORRUPT, path=str(path)
        )
    m = _matrix(head.transform)
    vertices, faces = _apply(vertices, faces, m[:3, :3] * head.scale, m[:3, 3])
    return TriangleMesh(vertices=vertices, faces=faces, scalp=None)
