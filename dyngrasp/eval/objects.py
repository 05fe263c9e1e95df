"""Objects for grasp evaluation and training: procedural shapes, pybullet's packaged
`random_urdfs` meshes, or meshes from a folder, and their convex parts for MuJoCo (which
collides every mesh geom as its convex hull)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from dyngrasp.exceptions import DyngraspError
from dyngrasp.labels.object_labels import cache_dir

MESH_SUFFIXES = (".obj", ".stl")
# Held-out shapes come from their own seed stream, never drawn by training-data generation.
HELD_OUT_STREAM = 7_000_003
MIN_SIZE_M, MAX_SIZE_M = 0.01, 0.25   # an object must fit the 30 x 24 cm bin and be seen
PROCEDURAL_KINDS = ("box", "cylinder", "capsule", "ellipsoid", "hull", "fish")
# Training data also meets thin plates and rounded boxes (superquadrics), from its own stream.
TRAINING_STREAM = 5_000_011
TRAINING_KINDS = (*PROCEDURAL_KINDS, "plate", "superquadric")
# pybullet's random_urdfs: training draws only from the first 600, evaluation from the next 100.
RANDOM_URDF_SPLITS = {"train": range(0, 600), "validation": range(600, 700)}
RANDOM_URDF_SCALE = 0.015   # the URDFs' own <mesh scale>: mesh units to metres
# Folders whose mesh cannot be used (pybullet 3.2): never drawn; a draw that falls on one
# takes the next of the same stream instead, so earlier draws that missed them stay the same.
RANDOM_URDF_UNUSABLE = {168: "its .obj has no triangles"}
RANDOM_URDF_STREAM = 6_000_007
# CoACD settings: 2-5 s a random_urdfs mesh (its defaults: 10-25 s), 4-10 parts.
COACD_OPTIONS = {"threshold": 0.1, "mcts_iterations": 50, "mcts_max_depth": 2, "preprocess_resolution": 30}


@dataclass(frozen=True)
class EvalObject:
    """A mesh in its own frame (origin at its centre of mass) and a name for reports."""

    name: str
    mesh: trimesh.Trimesh


def _random_hull(rng: np.random.Generator) -> trimesh.Trimesh:
    half = rng.uniform([0.015, 0.015, 0.015], [0.045, 0.03, 0.03])
    pts = rng.uniform(-1, 1, size=(24, 3)) * half
    return trimesh.convex.convex_hull(pts)


def procedural_object(kind: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """One shape of `kind` with a side the 8.5 cm gripper can close across (2-6 cm)."""
    u = rng.uniform
    if kind == "box":
        mesh = trimesh.creation.box((u(0.02, 0.06), u(0.02, 0.06), u(0.02, 0.08)))
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(u(0.012, 0.03), u(0.03, 0.09), sections=24)
    elif kind == "capsule":
        mesh = trimesh.creation.capsule(u(0.02, 0.07), u(0.01, 0.025), count=[12, 12])
    elif kind == "ellipsoid":
        mesh = trimesh.creation.icosphere(2, 1.0)
        mesh.apply_scale((u(0.015, 0.04), u(0.015, 0.03), u(0.015, 0.03)))
    elif kind == "hull":
        mesh = _random_hull(rng)
    elif kind == "plate":
        mesh = trimesh.creation.box((u(0.04, 0.09), u(0.03, 0.06), u(0.004, 0.01)))
    elif kind == "superquadric":
        # |x|^(2/e) + ... = 1 through the sphere's vertices; its hull keeps it convex for MuJoCo.
        v = trimesh.creation.icosphere(3, 1.0).vertices
        e = u(0.3, 1.0)
        v = np.sign(v) * np.abs(v) ** e * (u(0.015, 0.035), u(0.012, 0.03), u(0.012, 0.03))
        mesh = trimesh.convex.convex_hull(v)
    elif kind == "fish":
        mesh = trimesh.creation.icosphere(2, 1.0)
        mesh.apply_scale((u(0.04, 0.06), u(0.011, 0.016), u(0.018, 0.025)))
    else:
        raise DyngraspError(f"unknown procedural kind {kind!r}; one of {TRAINING_KINDS}")
    mesh.apply_translation(-mesh.center_mass)
    return mesh


def procedural_objects(count: int, seed: int) -> list[EvalObject]:
    """`count` held-out shapes, kinds in turn, sizes drawn from the seed."""
    rng = np.random.default_rng([HELD_OUT_STREAM, seed])
    out = []
    for i in range(count):
        kind = PROCEDURAL_KINDS[int(rng.integers(len(PROCEDURAL_KINDS)))]
        out.append(EvalObject(f"{kind}{i}", procedural_object(kind, rng)))
    return out


def training_objects(count: int, seed: int) -> list[EvalObject]:
    """`count` training shapes (never the held-out ones: a different seed stream)."""
    rng = np.random.default_rng([TRAINING_STREAM, seed])
    return [EvalObject(f"{k}{i}", procedural_object(k, rng))
            for i, k in enumerate(TRAINING_KINDS[int(rng.integers(len(TRAINING_KINDS)))]
                                  for _ in range(count))]


def random_urdfs_folder() -> Path:
    """Where pybullet's `random_urdfs` meshes are installed (the `pybullet` package ships them)."""
    try:
        import pybullet_data  # noqa: PLC0415 - only the mesh sets need it
    except ImportError as e:
        raise DyngraspError("the random_urdfs meshes come with pybullet: pip install 'pybullet>=3.2'") from e
    return Path(pybullet_data.getDataPath()) / "random_urdfs"


def random_urdf_indices(split: str, count: int | None = None, seed: int = 0) -> np.ndarray:
    """Folder numbers of pybullet's `random_urdfs` split ("train": 000-599, "validation":
    600-699): `count` of them drawn by `seed`, or all, sorted; never `RANDOM_URDF_UNUSABLE`."""
    if split not in RANDOM_URDF_SPLITS:
        raise DyngraspError(f"random_urdfs split {split!r}: one of {sorted(RANDOM_URDF_SPLITS)}")
    usable = np.array([i for i in RANDOM_URDF_SPLITS[split] if i not in RANDOM_URDF_UNUSABLE])
    if count is None:
        return usable
    rng = np.random.default_rng([RANDOM_URDF_STREAM, seed])
    drawn = rng.choice(np.array(RANDOM_URDF_SPLITS[split]), size=min(count, len(usable)), replace=False)
    kept = np.array([i for i in drawn if i not in RANDOM_URDF_UNUSABLE], int)
    extra = rng.choice(np.setdiff1d(usable, kept), size=len(drawn) - len(kept), replace=False)
    return np.sort(np.concatenate([kept, extra]))


def random_urdf_objects(split: str, count: int | None = None, seed: int = 0) -> list[EvalObject]:
    """The meshes of `random_urdf_indices` at their URDFs' own scale (mesh units x 0.015 = metres)."""
    root = random_urdfs_folder()
    return [_centred(f"urdf{i:03d}", _load_mesh(root / f"{i:03d}" / f"{i:03d}.obj", RANDOM_URDF_SCALE))
            for i in random_urdf_indices(split, count, seed)]


def _load_mesh(path: Path, scale: float) -> trimesh.Trimesh:
    mesh = trimesh.load(path, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise DyngraspError(f"{path}: no triangles in this mesh")
    mesh.apply_scale(scale)
    size = float(mesh.extents.max())
    if not MIN_SIZE_M <= size <= MAX_SIZE_M:
        raise DyngraspError(
            f"{path}: {size:.4g} m across at --scale {scale:g}; objects must be "
            f"{MIN_SIZE_M}-{MAX_SIZE_M} m to fit the bin and the gripper (wrong units? a mesh "
            f"in mm needs --scale 0.001)")
    return mesh


def _centred(name: str, mesh: trimesh.Trimesh) -> EvalObject:
    mesh.apply_translation(-(mesh.center_mass if mesh.is_watertight else mesh.centroid))
    return EvalObject(name, mesh)


def load_objects(folder: Path, scale: float = 1.0) -> list[EvalObject]:
    """Every .obj/.stl below `folder` (recursively), at its own scale times `scale`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DyngraspError(f"--objects {folder}: not a folder (or say 'procedural')")
    out = [_centred(path.stem, _load_mesh(path, scale))
           for path in sorted(p for p in folder.rglob("*") if p.suffix.lower() in MESH_SUFFIXES)]
    if not out:
        raise DyngraspError(f"--objects {folder}: no .obj or .stl meshes found below it")
    return out


def collision_parts(mesh: trimesh.Trimesh, max_parts: int = 16) -> list[trimesh.Trimesh]:
    """Convex pieces whose union is the mesh: itself when convex, else CoACD's decomposition
    (cached on disk by mesh hash; it takes seconds to minutes)."""
    if mesh.is_convex:
        return [mesh]
    h = hashlib.sha1(np.round(mesh.vertices, 6).tobytes() + mesh.faces.astype(np.int64).tobytes())
    path = cache_dir().parent / "coacd" / f"{h.hexdigest()[:20]}_{max_parts}_fast.npz"
    if path.exists():
        with np.load(path) as z:
            return [trimesh.Trimesh(z[f"v{i}"], z[f"f{i}"]) for i in range(int(z["n"]))]
    import coacd  # noqa: PLC0415 - only non-convex meshes need it

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), max_convex_hull=max_parts,
                             **COACD_OPTIONS)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": len(parts)}
    for i, (v, f) in enumerate(parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = np.asarray(v), np.asarray(f)
    np.savez_compressed(path, **arrays)
    return [trimesh.Trimesh(v, f) for v, f in parts]
