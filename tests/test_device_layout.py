"""The GPU state's layout and its memory estimate (gpu/layout.py), on the CPU: which arrays
follow the sort, which live in the boundary frame table, how the scratch gather packs its
groups, and how many bytes a particle costs by the estimate."""

from __future__ import annotations

import numpy as np
import pytest

from twinsph.geometry import build_particles
from twinsph.gpu.layout import (
    BYTES_PER_CELL,
    FRAME,
    GATHERED,
    RECOMPUTED,
    boundary_rows,
    bytes_per_boundary_particle,
    bytes_per_particle,
    estimate_device_bytes,
    gather_mode,
    host_column,
    particle_fields,
    scratch_groups,
    scratch_row_bytes,
)
from twinsph.particles import FLUID

#: The rates an evaluation writes for every particle after each sort: one buffer each. (No
#: cell_of: the kernels recompute each particle's cell from its position.)
RATES = {"drho", "acc", "visc_max", "n_fluid_neighbours", "contact_acc", "shift"}
#: The surface frames, one row per wall or body particle.
FRAMES = {"normal", "tangent1", "tangent2", "spacing", "curved"}


@pytest.mark.parametrize("integrator", ["verlet", "predictor-corrector", "verlet-dualsphysics"])
def test_only_the_rates_and_frames_escape_the_gather(integrator):
    fields = particle_fields(3, np.float32, has_frames=True, has_bodies=True,
                             integrator=integrator, shifting=True)
    storage = {f.name: f.storage for f in fields}
    assert {name for name, s in storage.items() if s == RECOMPUTED} == RATES
    assert {name for name, s in storage.items() if s == FRAME} == FRAMES
    # p is read out for every particle, and walls', bodies' and dropped particles' p is
    # never recomputed; the step's start values are state, not rates
    for name in ("x", "v", "rho", "p", "m", "kind", "original_id", "body_id", "frame_id"):
        assert storage[name] == GATHERED, name
    for name in ("x_start", "v_start", "rho_start"):
        if name in storage:
            assert storage[name] == GATHERED, name


def test_no_frames_without_walls_or_bodies():
    fields = particle_fields(2, np.float32, has_frames=False, has_bodies=False,
                             integrator="verlet", shifting=True)
    assert not {f.name for f in fields} & (FRAMES | {"frame_id"})
    assert bytes_per_boundary_particle(fields) == 0


def test_frame_ids_number_the_walls_and_bodies_in_scene_order():
    from twinsph import cases

    scene = cases.get("dam-break-body", 2, dx=0.0146)
    particles, _ = build_particles(scene, scene.resolve())
    ids = host_column(particles, "frame_id", particles.n, particles.dim)
    rows = boundary_rows(particles.kind)
    assert np.array_equal(ids[rows], np.arange(len(rows)))
    assert np.all(ids[particles.kind == FLUID] == -1)
    assert len(rows) == particles.n - particles.count(FLUID)
    # what the frame table drops, the fluid's frames, is zero (a read-out's fluid rows)
    for name in FRAMES:
        assert not np.any(getattr(particles, name)[particles.kind == FLUID]), name


def test_summation_density_alone_holds_a_summed_density():
    def names(summation):
        return {f.name: f.storage for f in particle_fields(
            2, np.float32, has_frames=True, has_bodies=False, integrator="verlet",
            shifting=False, summation=summation)}
    assert "rho_new" not in names(False)
    assert names(True)["rho_new"] == RECOMPUTED


# The dam break (walls, no body, velocity Verlet), bytes per particle: gathered arrays twice
# ('double') or once ('scratch': the scratch is acc's buffer, as wide as the widest gathered
# row), recomputed ones once, then the sort's 20 (the keys, their double buffer while they
# sort, sorted_index). 3D float32: gathered x, v 24 + rho, p 8 + kind 1 + original_id 4 =
# 37 (one mass per kind: no m; the walls one run of scene indices: no frame_id), twice = 74,
# or 37; drho, acc, visc_max 20 + n_fluid_neighbours (int16) 2 = 22; 20.
# Each wall particle adds its frame row once: normal, tangent1, tangent2 36 + spacing 8 +
# curved 1 = 45.
@pytest.mark.parametrize("dim,real,double,scratch,per_boundary", [
    (2, np.float32, 96, 67, 25), (2, np.float64, 160, 107, 49),
    (3, np.float32, 116, 79, 45), (3, np.float64, 200, 131, 89),
])
def test_dam_break_bytes_per_particle(dim, real, double, scratch, per_boundary):
    fields = particle_fields(dim, real, has_frames=True, has_bodies=False,
                             integrator="verlet", shifting=False, uniform_mass=True,
                             frames_by_id=True)
    assert bytes_per_particle(fields, "double") == double
    assert bytes_per_particle(fields, "scratch") == scratch
    assert bytes_per_boundary_particle(fields) == per_boundary
    n, n_boundary, cells = 10**6, 54_321, 123_456
    for gather, per_particle in (("double", double), ("scratch", scratch)):
        needed = per_particle * n + per_boundary * n_boundary + BYTES_PER_CELL * cells
        assert (estimate_device_bytes(n, n_boundary, cells, fields, gather)
                == int(1.1 * needed) + 2**26)


@pytest.mark.parametrize("dim,integrator", [(2, "verlet"), (3, "predictor-corrector"),
                                            (3, "verlet-dualsphysics")])
@pytest.mark.parametrize("n", [1, 1000, 12_345])
def test_scratch_groups_hold_every_gathered_array_once_within_the_scratch(dim, integrator, n):
    fields = particle_fields(dim, np.float32, has_frames=True, has_bodies=True,
                             integrator=integrator, shifting=True)
    gathered = {f.name: f.row_bytes() for f in fields if f.storage == GATHERED}
    groups = scratch_groups(fields, n)
    names = [name for g in groups for name in g.names]
    assert sorted(names) == sorted(gathered)  # each once
    width = scratch_row_bytes(fields)
    assert width == max(gathered.values())
    for g in groups:
        assert sum(g.sizes) <= n * width  # the rows fit one scratch row each
        assert g.sizes == tuple(n * gathered[name] for name in g.names)
        assert all(offset % 256 == 0 for offset in g.offsets)  # aligned regions
        ends = [o + s for o, s in zip(g.offsets, g.sizes, strict=True)]
        # no overlap
        assert all(end <= start for end, start in zip(ends, g.offsets[1:], strict=False))
    # fewer launches than arrays: the narrow rows share a group
    assert len(groups) < len(gathered)


def test_gather_mode_follows_the_scene_size(monkeypatch):
    from twinsph.gpu import layout
    from twinsph.gpu.layout import SCRATCH_FROM

    assert gather_mode(SCRATCH_FROM - 1) == "double"
    assert gather_mode(SCRATCH_FROM) == "scratch"
    monkeypatch.setattr(layout, "GATHER", "scratch")
    assert gather_mode(10) == "scratch"
    monkeypatch.setattr(layout, "GATHER", "double")
    assert gather_mode(10**9) == "double"
    monkeypatch.setattr(layout, "GATHER", "triple")
    with pytest.raises(ValueError, match="GATHER='triple'"):
        gather_mode(10)


def test_dynamic_boundary_walls_compile_without_the_wall_force_or_frames():
    """boundary='dbc': USE_DBC on, USE_WALLS off, no frame table."""
    from twinsph import cases
    from twinsph.gpu.modules import scene_config
    from twinsph.plan import make_plan

    scene = cases.get("dam-break", 3, dx=0.146 / 4, boundary="dbc")
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    plan = make_plan(params, particles)
    config = scene_config(params, plan, "float32")
    force = set(config.options("force"))
    assert {"-DUSE_DBC=1", "-DUSE_WALLS=0"} <= force
    assert "-DUSE_DBC=1" in config.options("density")
    fields = particle_fields(3, np.float32, plan.has_frames, plan.has_bodies, params.integrator,
                             params.shifting)
    assert not {f.name for f in fields} & (FRAMES | {"frame_id"})


def test_one_mass_per_kind_leaves_the_mass_array_out():
    """The cases have one particle mass per kind: the kernels take it from the Physics
    constants (UNIFORM_MASS) and the device holds no m. Two bodies of different density
    give two body masses: then m is a gathered array as before."""
    from twinsph import Scene, cases
    from twinsph.gpu.layout import kind_masses
    from twinsph.gpu.modules import scene_config
    from twinsph.gpu.physics import pack_physics
    from twinsph.particles import BODY, LOST, WALL
    from twinsph.plan import make_plan

    scene = cases.get("dam-break-body", 2, dx=0.0146)
    params = scene.resolve()
    particles, _ = build_particles(scene, params)
    masses = kind_masses(particles)
    assert masses is not None
    for k, mass in zip((FLUID, WALL, BODY), masses, strict=True):
        assert np.all(particles.m[particles.kind == k] == mass)
    particles.kind[0] = LOST  # a dropped fluid particle keeps the fluid's mass
    assert kind_masses(particles) == masses
    plan = make_plan(params, particles)
    assert "-DUNIFORM_MASS=1" in scene_config(params, plan, "float32", True).options("force")
    assert "-DUNIFORM_MASS=0" in scene_config(params, plan, "float32").options("density")
    packed = pack_physics(params, np.ones(2), np.float64, masses)
    assert (packed["mass_fluid"][0], packed["mass_wall"][0], packed["mass_body"][0]) == masses
    names = {f.name for f in particle_fields(2, np.float32, True, True, "verlet", False,
                                             uniform_mass=True)}
    assert "m" not in names
    assert "m" in {f.name for f in particle_fields(2, np.float32, True, True, "verlet", False)}

    # repulsive bodies' particles share their body's mass (boundary 'adami' gives them a
    # fluid particle's, so that every kind has one mass again)
    two = Scene(dim=2, dx=0.02, boundary="repulsive")
    two.add_fluid_box((0.0, 0.0), (0.4, 0.2))
    two.add_tank((0.0, 0.0), (1.0, 0.6))
    two.add_body("rectangle", (0.6, 0.4), (0.1, 0.1), density=500.0)
    two.add_body("rectangle", (0.8, 0.4), (0.1, 0.1), density=800.0)
    particles, _ = build_particles(two, two.resolve())
    assert kind_masses(particles) is None


def test_frame_rows_follow_from_the_scene_index_where_the_walls_are_one_run():
    """The scenes put the fluid first, so the walls and bodies are one run of scene indices:
    a frame-table row is the scene index less the first's (sph.cuh frame_row, FRAME_BY_ID)
    and no frame_id is held. Walls interleaved with fluid keep the gathered frame_id."""
    from twinsph import cases
    from twinsph.gpu.layout import first_boundary_id

    scene = cases.get("dam-break-body", 2, dx=0.0146)
    particles, _ = build_particles(scene, scene.resolve())
    first = first_boundary_id(particles.kind)
    ids = host_column(particles, "frame_id", particles.n, particles.dim)
    rows = boundary_rows(particles.kind)
    assert first is not None and np.array_equal(ids[rows], rows - first)
    kind = particles.kind.copy()
    kind[[first, first - 1]] = kind[[first - 1, first]]  # a fluid particle amid the walls
    assert first_boundary_id(kind) is None
    assert first_boundary_id(np.zeros(5, np.int8)) is None  # no wall, no frame table
    fields = {f.name for f in particle_fields(2, np.float32, True, True, "verlet", False,
                                              frames_by_id=True)}
    assert "frame_id" not in fields and "normal" in fields
