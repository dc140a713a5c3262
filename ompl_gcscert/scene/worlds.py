"""Generated obstacle sets: the city-like worlds of the aerial scenes.

A scene file may hold a ``[generated_obstacles]`` table instead of (or besides) spelling out its
``[[obstacle]]`` entries::

    [generated_obstacles]
    generator = "city"
    params = { world = "$world", size = 48.0 }

:func:`generate_obstacles` expands it into plain ``[[obstacle]]`` specs before the scene is built,
so everything downstream (the oracle, the geometry hash, the replay) sees ordinary boxes. The
city is a deterministic function of its parameters: a world number K draws its layout from a
small integer hash stream of its own (:class:`WorldStream`, no NumPy generator, so a world is the
same on every install), and a library built for it is refused if the generator ever changes the
geometry (the geometry hash covers the expanded obstacles).

What a city holds (lengths in metres, z up, the ground's top at z = 0):

- a ground slab under the whole square ``[0, size]²``;
- an n × n grid of blocks (n = 4 or 5) inside a ring road of width ``ring``, separated by streets
  of one width per world (2.5–4 m); most blocks hold one tower, a pair of buildings with a narrow
  alley between them (1.2–2 m), or an L of two wings; some are empty plazas;
- thin walls (0.15 m) across streets, some with a gate, lower than the buildings around them;
- overhangs: skybridges between two buildings facing each other across a street, and arcade
  slabs sticking out over a street a few metres above it;
- the ``pads``: nothing is placed within ``pad_clearance`` of the five landing pads (the ring
  road's corners and the city's centre, at ``pad_height``), which the scene names as start and
  goal configurations.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "CITY_PARAMS",
    "GENERATORS",
    "WorldStream",
    "city_obstacles",
    "city_pads",
    "generate_obstacles",
]

#: Parameters of the ``city`` generator and their defaults (m where a length).
CITY_PARAMS: dict[str, Any] = {
    "world": 0,
    "size": 48.0,
    "ring": 4.0,
    "pad_height": 1.5,
    "pad_clearance": 2.0,
    "max_height": 22.0,
}

_MASK = (1 << 64) - 1


def _mix(z: int) -> int:
    """SplitMix64's output function (a bijection of 64-bit integers)."""
    z &= _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


class WorldStream:
    """A deterministic stream of numbers for world ``world`` (SplitMix64; the same on every install).

    Parameters
    ----------
    world : int
        The world number; ``salt`` separates independent streams of one world.
    """

    def __init__(self, world: int, salt: int = 0x5EED) -> None:
        # the seed goes through the output mix first: consecutive worlds must not share a stream
        # shifted by a few draws (SplitMix64's state only ever advances by one constant)
        self._state = _mix((int(salt) << 32) ^ int(world))

    def _next(self) -> int:
        self._state = (self._state + 0x9E3779B97F4A7C15) & _MASK
        return _mix(self._state)

    def uniform(self, lo: float = 0.0, hi: float = 1.0) -> float:
        """A float in ``[lo, hi)``, rounded to the centimetre (world files stay readable)."""
        u = (self._next() >> 11) / float(1 << 53)
        return round(lo + (hi - lo) * u, 2)

    def chance(self, p: float) -> bool:
        """True with probability ``p``."""
        return (self._next() >> 11) / float(1 << 53) < p

    def integer(self, lo: int, hi: int) -> int:
        """An integer in ``[lo, hi]``."""
        return lo + self._next() % (hi - lo + 1)


def city_pads(params: Mapping[str, Any] | None = None) -> dict[str, tuple[float, float, float]]:
    """The five landing pads of a city (m): the ring road's corners and the centre."""
    p = _city_params(params or {})
    s, h, e = p["size"], p["pad_height"], p["ring"] / 2
    return {
        "pad_sw": (e, e, h),
        "pad_se": (s - e, e, h),
        "pad_nw": (e, s - e, h),
        "pad_ne": (s - e, s - e, h),
        "pad_c": (s / 2, s / 2, h),
    }


def _city_params(params: Mapping[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(params) - set(CITY_PARAMS))
    if unknown:
        raise ValueError(f"city: unknown parameter(s) {unknown}; known: {sorted(CITY_PARAMS)}")
    out = dict(CITY_PARAMS)
    for key, value in params.items():
        default = CITY_PARAMS[key]
        try:
            out[key] = int(value) if isinstance(default, int) else float(value)
        except (TypeError, ValueError):
            raise ValueError(f"city: {key} must be a number, got {value!r}") from None
    if out["world"] < 0:
        raise ValueError(f"city: world must be >= 0, got {out['world']}")
    if not out["size"] >= 30.0 or not 2.0 <= out["ring"] <= out["size"] / 4:
        raise ValueError("city: size must be >= 30 m and ring in [2, size / 4] m")
    return out


def _box(
    name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]
) -> dict[str, Any]:
    """An axis-aligned box obstacle spec from its corners (m)."""
    size = [round(b - a, 4) for a, b in zip(lo, hi)]
    xyz = [round((a + b) / 2, 4) for a, b in zip(lo, hi)]
    return {"name": name, "shape": "box", "size": size, "xyz": xyz}


def _clear_of_pads(lo, hi, pads, clearance: float) -> bool:
    """True when the box ``[lo, hi]`` keeps ``clearance`` (m) from every pad."""
    for p in pads:
        d2 = sum(max(a - x, 0.0, x - b) ** 2 for a, b, x in zip(lo, hi, p))
        if d2 < clearance**2:
            return False
    return True


def city_obstacles(params: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The obstacles of city ``params["world"]`` as ``[[obstacle]]`` specs (boxes, m).

    Deterministic in the parameters (see the module docstring for what a city holds).
    """
    p = _city_params(params)
    rs = WorldStream(p["world"])
    size, ring, top = p["size"], p["ring"], p["max_height"]
    pads = list(city_pads(p).values())
    n = 4 if rs.chance(0.5) else 5
    street = rs.uniform(2.5, 4.0)
    inner = size - 2 * ring
    block = (inner - (n - 1) * street) / n
    obstacles = [_box("ground", (-2.0, -2.0, -0.2), (size + 2.0, size + 2.0, 0.0))]
    # buildings: per block a tower, a pair with an alley, an L of two wings, or nothing (a plaza)
    buildings: dict[tuple[int, int], list[tuple[tuple[float, ...], tuple[float, ...]]]] = {}
    for i in range(n):
        for j in range(n):
            x0, y0 = ring + i * (block + street), ring + j * (block + street)
            x1, y1 = x0 + block, y0 + block
            centre_block = n % 2 == 1 and i == j == n // 2
            kind = (
                "plaza"
                if centre_block or rs.chance(0.12)
                else ("tower", "pair", "ell")[rs.integer(0, 2)]
            )
            parts = []
            if kind == "tower":
                fx, fy = rs.uniform(0.55, 0.95) * block, rs.uniform(0.55, 0.95) * block
                ox, oy = rs.uniform(0, block - fx), rs.uniform(0, block - fy)
                parts.append(
                    ((x0 + ox, y0 + oy, 0.0), (x0 + ox + fx, y0 + oy + fy, rs.uniform(4.0, top)))
                )
            elif kind == "pair":
                gap = rs.uniform(1.2, 2.0)
                cut = rs.uniform(0.35, 0.65) * (block - gap)
                h1, h2 = rs.uniform(4.0, top), rs.uniform(4.0, top)
                if rs.chance(0.5):  # alley along y
                    parts += [
                        ((x0, y0, 0.0), (x0 + cut, y1, h1)),
                        ((x0 + cut + gap, y0, 0.0), (x1, y1, h2)),
                    ]
                else:  # alley along x
                    parts += [
                        ((x0, y0, 0.0), (x1, y0 + cut, h1)),
                        ((x0, y0 + cut + gap, 0.0), (x1, y1, h2)),
                    ]
            elif kind == "ell":
                wing = rs.uniform(0.35, 0.5) * block
                h1, h2 = rs.uniform(4.0, top), rs.uniform(4.0, top)
                parts.append(((x0, y0, 0.0), (x0 + wing, y1, h1)))
                parts.append(((x0 + wing, y0, 0.0), (x1, y0 + wing, h2)))
            kept = [
                (lo, hi) for lo, hi in parts if _clear_of_pads(lo, hi, pads, p["pad_clearance"])
            ]
            buildings[(i, j)] = kept
            for k, (lo, hi) in enumerate(kept):
                obstacles.append(_box(f"b{i}{j}_{kind}{k}", lo, hi))
    obstacles += _thin_walls(rs, n, block, street, ring, buildings, pads, p["pad_clearance"])
    obstacles += _overhangs(rs, n, block, street, ring, buildings, pads, p["pad_clearance"])
    return obstacles


def _street_segments(n: int, block: float, street: float, ring: float):
    """Interior street segments between two blocks: ``(axis, lo, hi, a, b)`` where the street runs
    along ``axis`` ("x" or "y") between blocks ``a`` and ``b`` over ``[lo, hi]`` across it."""
    out = []
    for i in range(n - 1):
        for j in range(n):
            # the street between block column i and i + 1 runs along y; segment beside block row j
            x0 = ring + (i + 1) * block + i * street
            out.append(("y", x0, x0 + street, (i, j), (i + 1, j)))
            out.append(("x", x0, x0 + street, (j, i), (j, i + 1)))
    return out


def _segment_span(
    axis: str, j: int, block: float, street: float, ring: float
) -> tuple[float, float]:
    """Extent (m) of block row/column ``j`` along a street that runs along ``axis``."""
    lo = ring + j * (block + street)
    return lo, lo + block


def _thin_walls(
    rs: WorldStream, n, block, street, ring, buildings, pads, clearance
) -> list[dict[str, Any]]:
    """1–3 walls 0.15 m thick across streets, lower than the buildings; some with a gate."""
    segs = _street_segments(n, block, street, ring)
    out = []
    for w in range(rs.integer(1, 3)):
        axis, c0, c1, a, _ = segs[rs.integer(0, len(segs) - 1)]
        j = a[1] if axis == "y" else a[0]
        s0, s1 = _segment_span(axis, j, block, street, ring)
        at = rs.uniform(s0 + 0.3 * block, s1 - 0.3 * block)  # along the street
        h = rs.uniform(3.0, 7.0)
        pieces = [(c0, c1)]
        if rs.chance(0.5):  # a gate: two pieces with a 1.2-1.8 m gap
            g = rs.uniform(1.2, 1.8)
            g0 = rs.uniform(c0, c1 - g)
            pieces = [(c0, g0), (g0 + g, c1)]
        for k, (u0, u1) in enumerate(pieces):
            if u1 - u0 < 0.2:
                continue
            if axis == "y":  # the street runs along y: the wall spans x, thin in y
                lo, hi = (u0, at - 0.075, 0.0), (u1, at + 0.075, h)
            else:
                lo, hi = (at - 0.075, u0, 0.0), (at + 0.075, u1, h)
            if _clear_of_pads(lo, hi, pads, clearance):
                out.append(_box(f"wall{w}_{k}", lo, hi))
    return out


def _overhangs(
    rs: WorldStream, n, block, street, ring, buildings, pads, clearance
) -> list[dict[str, Any]]:
    """Skybridges between buildings facing each other across a street, and arcade slabs."""
    out = []
    segs = _street_segments(n, block, street, ring)
    tries = 0
    bridges = rs.integer(1, 3)
    while bridges and tries < 40:
        tries += 1
        axis, c0, c1, a, b = segs[rs.integer(0, len(segs) - 1)]
        k = 0 if axis == "y" else 1  # the coordinate across the street
        facing = [
            (A, B)
            for A in buildings.get(a, [])
            for B in buildings.get(b, [])
            if B[0][k] - A[1][k] <= street + 3.0
        ]
        if not facing:
            continue
        A, B = facing[rs.integer(0, len(facing) - 1)]
        c0, c1 = A[1][k], B[0][k]  # from A's face to B's, across the street
        along = 1 - k
        s0, s1 = max(A[0][along], B[0][along]), min(A[1][along], B[1][along])
        low = min(A[1][2], B[1][2])
        width = 2.5
        if s1 - s0 < width + 0.5 or low < 6.0:
            continue
        at = rs.uniform(s0, s1 - width)
        z0 = rs.uniform(3.0, low - 2.0)
        lo, hi = [0.0] * 3, [0.0] * 3
        lo[k], hi[k] = c0, c1
        lo[along], hi[along] = at, at + width
        lo[2], hi[2] = z0, z0 + 0.8
        if _clear_of_pads(lo, hi, pads, clearance):
            out.append(_box(f"bridge{len(out)}", tuple(lo), tuple(hi)))
            bridges -= 1
    for m in range(rs.integer(1, 3)):
        keys = [key for key in sorted(buildings) if buildings[key]]
        if not keys:
            break
        key = keys[rs.integer(0, len(keys) - 1)]
        lo_b, hi_b = buildings[key][0]
        if hi_b[2] < 6.0:
            continue
        side = rs.integer(0, 3)  # which face: -x, +x, -y, +y
        depth = min(1.5, street - 1.0)
        z0 = rs.uniform(3.0, 5.0)
        lo, hi = list(lo_b), list(hi_b)
        k = 0 if side < 2 else 1
        if side % 2 == 0:
            lo[k], hi[k] = lo_b[k] - depth, lo_b[k]
        else:
            lo[k], hi[k] = hi_b[k], hi_b[k] + depth
        lo[2], hi[2] = z0, z0 + 0.3
        if _clear_of_pads(lo, hi, pads, clearance):
            out.append(_box(f"arcade{m}", tuple(lo), tuple(hi)))
    return out


#: Generator name → function of its parameters returning ``[[obstacle]]`` specs.
GENERATORS = {"city": city_obstacles}


def generate_obstacles(table: Mapping[str, Any], source: str = "<scene>") -> list[dict[str, Any]]:
    """The ``[[obstacle]]`` specs a scene's ``[generated_obstacles]`` table stands for.

    ``ValueError`` naming ``source`` for an unknown generator or bad parameters.
    """
    kind = table.get("generator")
    if kind not in GENERATORS:
        raise ValueError(
            f"{source}: [generated_obstacles]: generator must be one of {sorted(GENERATORS)}, got {kind!r}"
        )
    params = table.get("params", {})
    if not isinstance(params, Mapping):
        raise ValueError(f"{source}: [generated_obstacles]: params must be a table")  # noqa: TRY004
    try:
        return GENERATORS[kind](params)
    except ValueError as exc:
        raise ValueError(f"{source}: [generated_obstacles]: {exc}") from None
