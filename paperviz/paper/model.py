"""The frozen description of a sheet: rest state, masses and constraints as flat arrays.

Particles are numbered row by row, i = iy·nx + ix, and rest flat in the x–y plane centred on
the origin. Every grid edge and both diagonals of every quad are stretch constraints. Bending
is carried by dihedral hinges of *both* triangulations of the grid (each quad split along
one diagonal, then along the other), each at half stiffness: a single triangulation has a
soft zig-zag mode that made a clamped strip droop 1.8× too far; the pair is symmetric and
bends like the plate it stands for (see docs/physics.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paperviz.paper.bending import BendingStencil, bending_stencil
from paperviz.paper.hinge import hinge_angles_and_gradients
from paperviz.paper.spec import AIR_DENSITY_KG_M3, PaperSpec

HINGE_ALONG_X = 0  # hinge on an edge parallel to x: bends β (curvature along y)
HINGE_ALONG_Y = 1  # hinge on an edge parallel to y: bends α (curvature along x)
HINGE_DIAGONAL = 2


@dataclass(frozen=True, eq=False)
class SheetModel:
    """Everything about a sheet that does not change while it moves.

    particle_q_rest: (N, 3) float64 rest positions (m).
    particle_mass, particle_inv_mass: (N,) float64 (kg, 1/kg).
    distance_ids: (M, 2) int32, distance_rest_len: (M,) float64 (m),
        distance_compliance: (M,) float64 (m/N; 0 is rigid), ordered by graph colour,
        distance_colour_starts: (C+1,) int64 where each colour begins.
    hinge_ids: (H, 4) int32 as (edge start, edge end, left wing, right wing),
        hinge_stiffness: (H,) float64 (N·m/rad), hinge_colour_starts: (C+1,) int64,
        hinge_kind: (H,) int8 (HINGE_*).
    fold_hinges: (F, 2) int32, for each interior grid edge the two hinges (one per
        triangulation) whose mean angle is the fold angle on that edge; fold_kind: (F,) int8;
        fold_neighbours: (F, 2) int32, the parallel grid edges on the neighbouring grid lines
        (-1 where there is none); fold_mid_rest: (F, 2) float64 x, y of the edge's middle.
    substeps: substeps per time step (the spec's, or chosen for the stiffest hinge).
    solve_hinges: whether the solver enforces hinge bending (physical model) or only
        measures hinge angles (faithful model, which bends through distance constraints).
    """

    spec: PaperSpec
    nx: int
    ny: int
    particle_q_rest: np.ndarray
    particle_mass: np.ndarray
    particle_inv_mass: np.ndarray
    distance_ids: np.ndarray
    distance_rest_len: np.ndarray
    distance_compliance: np.ndarray
    distance_colour_starts: np.ndarray
    hinge_ids: np.ndarray
    hinge_stiffness: np.ndarray
    hinge_colour_starts: np.ndarray
    hinge_kind: np.ndarray
    fold_hinges: np.ndarray
    fold_kind: np.ndarray
    fold_neighbours: np.ndarray
    fold_mid_rest: np.ndarray
    triangles: np.ndarray
    solve_hinges: bool
    drag_rate_1_s: float
    substeps: int
    air_k_1_m: float = 0.0  # ½·ρ·C_d·area/mass: a patch moving at v_n along its normal slows by air_k·v_n² (m/s²)
    bending: BendingStencil | None = None  # the quadratic bending form (spec.bending_energy "quadratic")

    @property
    def particle_count(self) -> int:
        return self.nx * self.ny

    @property
    def line_sweeps(self) -> int:
        """Sweeps of whole grid lines per substep in place of the single distances
        (paperviz.paper.stretch): the spec's for the physical model, none for the faithful one
        (the seed's rigid distances)."""
        return self.spec.line_sweeps if self.solve_hinges else 0

    @property
    def cg_iterations(self) -> int:
        """The most conjugate-gradient iterations of the whole sheet's distances per substep
        (paperviz.paper.stretch_cg): the spec's for the physical model with the quadratic
        bending, none otherwise."""
        return self.spec.cg_iterations if self.solve_hinges and self.bending is not None else 0

    @property
    def grip_sweeps(self) -> int:
        """Extra sweeps per substep of the distances near the grip (the spec's; none for the
        faithful model)."""
        return self.spec.grip_sweeps if self.solve_hinges else 0

    @property
    def rigid_distances(self) -> bool:
        """Whether every distance constraint has zero compliance (the faithful model)."""
        return not bool(np.any(self.distance_compliance))

    def index(self, ix: int, iy: int) -> int:
        """Particle index of grid node (ix, iy); negative values count from the far side."""
        return (iy % self.ny) * self.nx + (ix % self.nx)

    def edge_alpha(self, side: int = 0) -> np.ndarray:
        """Particle ids along an α edge (parallel to x): side 0 at y min, 1 at y max."""
        iy = 0 if side == 0 else self.ny - 1
        return np.arange(self.nx, dtype=np.int32) + iy * self.nx

    def edge_beta(self, side: int = 0) -> np.ndarray:
        """Particle ids along a β edge (parallel to y): side 0 at x min, 1 at x max."""
        ix = 0 if side == 0 else self.nx - 1
        return np.arange(self.ny, dtype=np.int32) * self.nx + ix


def _grid_positions(spec: PaperSpec) -> np.ndarray:
    xs = (np.arange(spec.nx) - (spec.nx - 1) / 2) * spec.spacing_x_m
    ys = (np.arange(spec.ny) - (spec.ny - 1) / 2) * spec.spacing_y_m
    gx, gy = np.meshgrid(xs, ys)  # (ny, nx): row iy, column ix
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)


def _particle_masses(spec: PaperSpec) -> np.ndarray:
    if spec.bending_model == "faithful":
        # The seed paper: total mass divided by the number of particles.
        return np.full(spec.particle_count, spec.mass_kg / spec.particle_count)
    # Lumped by the area each particle stands for: edges hold half a cell, corners a quarter.
    wx = np.ones(spec.nx)
    wx[[0, -1]] = 0.5
    wy = np.ones(spec.ny)
    wy[[0, -1]] = 0.5
    share = np.outer(wy, wx).ravel()
    return spec.mass_kg * share / share.sum()


def _triangles(nx: int, ny: int, diagonal: int) -> np.ndarray:
    tris = []
    for iy in range(ny - 1):
        for ix in range(nx - 1):
            a = iy * nx + ix
            b, c, d = a + 1, a + nx, a + nx + 1
            if diagonal == 0:
                tris += [(a, b, d), (a, d, c)]
            else:
                tris += [(a, b, c), (b, d, c)]
    return np.asarray(tris, dtype=np.int32)


def colour_order(ids: np.ndarray, particle_count: int) -> tuple[np.ndarray, np.ndarray]:
    """A permutation grouping constraints by a greedy graph colouring, and colour starts.

    Constraints of one colour share no particle, so a colour can be solved all at once (the
    numpy reference does) with the same result as one by one (the numba kernel does);
    sweeping colour by colour was also measured faster than natural order here.
    Returns (order, starts): starts[c]..starts[c+1] index colour c in the ordered array.
    """
    colours = np.full(len(ids), -1, dtype=np.int64)
    used: list[set[int]] = [set() for _ in range(particle_count)]
    for k, row in enumerate(ids):
        taken = set().union(*(used[p] for p in row))
        c = 0
        while c in taken:
            c += 1
        colours[k] = c
        for p in row:
            used[p].add(c)
    order = np.argsort(colours, kind="stable")
    counts = np.bincount(colours, minlength=1) if len(ids) else np.zeros(0, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return order, starts


def _distance_pairs(spec: PaperSpec, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nx, ny = spec.nx, spec.ny
    if spec.bending_model == "physical":
        edges = {tuple(sorted((int(t[i]), int(t[(i + 1) % 3])))) for t in tris for i in range(3)}
        pairs = np.asarray(sorted(edges), dtype=np.int32)
        return pairs, np.zeros(len(pairs), dtype=bool)
    # The seed paper: neighbours (stretch), then both diagonals and skip-one (bending).
    stretch, bend = [], []
    for iy in range(ny):
        for ix in range(nx):
            i = iy * nx + ix
            if ix + 1 < nx:
                stretch.append((i, i + 1))
            if iy + 1 < ny:
                stretch.append((i, i + nx))
            if ix + 1 < nx and iy + 1 < ny:
                bend += [(i, i + nx + 1), (i + 1, i + nx)]
            if ix + 2 < nx:
                bend.append((i, i + 2))
            if iy + 2 < ny:
                bend.append((i, i + 2 * nx))
    pairs = np.asarray(stretch + bend, dtype=np.int32)
    is_bend = np.zeros(len(pairs), dtype=bool)
    is_bend[len(stretch):] = True
    return pairs, is_bend


def _hinges(q: np.ndarray, tris: np.ndarray) -> np.ndarray:
    by_edge: dict[tuple[int, int], list[int]] = {}
    for t in tris:
        for i in range(3):
            a, b, w = int(t[i]), int(t[(i + 1) % 3]), int(t[(i + 2) % 3])
            by_edge.setdefault((min(a, b), max(a, b)), []).append(w)
    hinges = []
    for (a, b), wings in sorted(by_edge.items()):
        if len(wings) != 2:
            continue
        w0, w1 = wings
        e = q[b] - q[a]
        left = e[0] * (q[w0, 1] - q[a, 1]) - e[1] * (q[w0, 0] - q[a, 0])
        if left < 0:  # make w0 the left wing of a→b
            w0, w1 = w1, w0
        hinges.append((a, b, w0, w1))
    return np.asarray(hinges, dtype=np.int32)


def _hinge_kinds(q: np.ndarray, hinges: np.ndarray) -> np.ndarray:
    d = np.abs(q[hinges[:, 1], :2] - q[hinges[:, 0], :2])
    kind = np.full(len(hinges), HINGE_DIAGONAL, dtype=np.int8)
    kind[d[:, 1] < 1e-12] = HINGE_ALONG_X
    kind[d[:, 0] < 1e-12] = HINGE_ALONG_Y
    return kind


def _folds(q: np.ndarray, hinges: np.ndarray, kind: np.ndarray, spec: PaperSpec):
    """Pair the two hinges of every interior grid edge and find its parallel neighbours."""
    by_edge: dict[tuple[int, int], list[int]] = {}
    for h, (a, b) in enumerate(hinges[:, :2]):
        if kind[h] != HINGE_DIAGONAL:
            by_edge.setdefault((int(min(a, b)), int(max(a, b))), []).append(h)
    edges = sorted(by_edge)
    fold_hinges = np.asarray([by_edge[e] for e in edges], dtype=np.int32).reshape(-1, 2)
    fold_kind = kind[fold_hinges[:, 0]].astype(np.int8)
    mid = np.asarray([0.5 * (q[a, :2] + q[b, :2]) for a, b in edges]).reshape(-1, 2)
    cell = np.array([spec.spacing_x_m, spec.spacing_y_m])
    grid = np.rint(mid / cell * 2).astype(np.int64)  # half-cell units, exact
    key = {(int(k), int(g[0]), int(g[1])): f for f, (k, g) in enumerate(zip(fold_kind, grid))}
    neighbours = np.full((len(edges), 2), -1, dtype=np.int32)
    for f, (k, g) in enumerate(zip(fold_kind, grid)):
        # The parallel edges one grid line away, across the edge's own line.
        dx, dy = (0, 2) if k == HINGE_ALONG_X else (2, 0)
        for j, sgn in enumerate((-1, 1)):
            neighbours[f, j] = key.get((int(k), int(g[0]) + sgn * dx, int(g[1]) + sgn * dy), -1)
    return fold_hinges, fold_kind, neighbours, mid


# Substeps are chosen so that h·ω stays under this for the stiffest hinge; the small-step
# error of XPBD grows with h·ω (a clamped strip's droop is within 2 % of converged at 0.15).
STEP_OMEGA = 0.15
MIN_SUBSTEPS, MAX_SUBSTEPS = 4, 400


def choose_substeps(spec: PaperSpec, q: np.ndarray, hinges: np.ndarray, stiffness, inv_mass) -> int:
    """Substeps per dt_s for the physical model: enough for its fastest hinge mode."""
    if spec.substeps:
        return spec.substeps
    if spec.bending_model == "faithful":
        return 1
    _, grad = hinge_angles_and_gradients(q, hinges)
    response = np.sum(inv_mass[hinges] * np.sum(grad * grad, axis=2), axis=1)
    omega = float(np.sqrt(np.max(stiffness * response)))
    n = int(np.ceil(spec.dt_s * omega / STEP_OMEGA))
    return int(np.clip(n, MIN_SUBSTEPS, MAX_SUBSTEPS))


# The quadratic form's force is explicit: substeps keep h·ω ≤ QUADRATIC_STEP_OMEGA for its
# fastest mode (ω² ≈ 48·D/(σ·h⁴) on square cells), and there are at least QUADRATIC_SUBSTEPS:
# as many as fit, with the line and grip sweeps, in 1.25× the hinge model's 6-substep step on
# A4 (bench/sim.py); more converge further (docs/physics.md, "Stretching").
QUADRATIC_STEP_OMEGA = 0.3
QUADRATIC_SUBSTEPS = 10
CG_SUBSTEPS = 4  # the fewest with every distance solved together (stretch_cg); A4 takes 5 for its h·ω ≤ 0.3


def quadratic_substeps(spec: PaperSpec) -> int:
    """Substeps per dt_s for the quadratic bending form (spec.substeps if it sets them)."""
    if spec.substeps:
        return spec.substeps
    sigma = spec.mass_kg / spec.area_m2
    d = max(spec.bending_rigidity_nm, spec.bending_rigidity_nm * spec.bending_anisotropy)
    cell = min(spec.spacing_x_m, spec.spacing_y_m)
    omega = np.sqrt(48.0 * d / (sigma * cell**4))
    n = max(np.ceil(spec.dt_s * omega / QUADRATIC_STEP_OMEGA), CG_SUBSTEPS if spec.cg_iterations else QUADRATIC_SUBSTEPS)
    return int(np.clip(n, MIN_SUBSTEPS, MAX_SUBSTEPS))


def build_model(spec: PaperSpec) -> SheetModel:
    """Build the frozen sheet model (rest state and ordered constraints) for a spec."""
    q = _grid_positions(spec)
    n = spec.particle_count
    mass = _particle_masses(spec)
    tris = _triangles(spec.nx, spec.ny, 0)
    tris_other = _triangles(spec.nx, spec.ny, 1)

    pairs, is_bend = _distance_pairs(spec, np.concatenate([tris, tris_other]))
    order, distance_starts = colour_order(pairs, n)
    pairs, is_bend = pairs[order], is_bend[order]
    rest = np.linalg.norm(q[pairs[:, 1]] - q[pairs[:, 0]], axis=1)
    if spec.bending_model == "physical":
        compliance = np.full(len(pairs), 1.0 / spec.stretch_stiffness_n_m)
    else:
        compliance = np.zeros(len(pairs))  # the paper's PBD: every constraint rigid

    hinges = np.concatenate([_hinges(q, tris), _hinges(q, tris_other)])
    hinge_order, hinge_starts = colour_order(hinges, n)
    hinges = hinges[hinge_order]
    kind = _hinge_kinds(q, hinges)
    fold_hinges, fold_kind, fold_neighbours, fold_mid = _folds(q, hinges, kind, spec)
    # Discrete-shell stiffness k = D·|e|²/(A1 + A2), halved as every edge is hinged twice:
    # exact for a cylinder bent along a grid axis.
    e2 = np.sum((q[hinges[:, 1]] - q[hinges[:, 0]]) ** 2, axis=1)
    area_pair = spec.spacing_x_m * spec.spacing_y_m
    d_x = spec.bending_rigidity_nm
    d_y = spec.bending_rigidity_nm * spec.bending_anisotropy
    rigidity = np.where(kind == HINGE_ALONG_Y, d_x, np.where(kind == HINGE_ALONG_X, d_y, np.sqrt(d_x * d_y)))
    stiffness = 0.5 * rigidity * e2 / area_pair

    arrays = dict(
        particle_q_rest=q,
        particle_mass=mass,
        particle_inv_mass=1.0 / mass,
        distance_ids=np.ascontiguousarray(pairs, dtype=np.int32),
        distance_rest_len=rest,
        distance_compliance=compliance,
        distance_colour_starts=distance_starts,
        hinge_ids=np.ascontiguousarray(hinges, dtype=np.int32),
        hinge_stiffness=stiffness,
        hinge_colour_starts=hinge_starts,
        hinge_kind=kind,
        fold_hinges=fold_hinges,
        fold_kind=fold_kind,
        fold_neighbours=fold_neighbours,
        fold_mid_rest=fold_mid,
        triangles=tris,
    )
    for a in arrays.values():
        a.setflags(write=False)
    quadratic = spec.bending_model == "physical" and spec.bending_energy == "quadratic"
    stencil = bending_stencil(spec.nx, spec.ny, spec.spacing_x_m, spec.spacing_y_m, d_x, d_y, hinges, fold_hinges) if quadratic else None
    return SheetModel(
        bending=stencil,
        spec=spec,
        nx=spec.nx,
        ny=spec.ny,
        solve_hinges=spec.bending_model == "physical",
        drag_rate_1_s=spec.drag_kg_s / spec.mass_kg,
        air_k_1_m=0.5 * AIR_DENSITY_KG_M3 * spec.air_drag_coefficient * spec.area_m2 / spec.mass_kg,
        substeps=choose_substeps(spec, q, hinges, stiffness, 1.0 / mass) if not quadratic else quadratic_substeps(spec),
        **arrays,
    )
