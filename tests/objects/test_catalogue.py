"""The object catalogue: generated model files, Drake parsing, mass properties, resting
poses, point clouds, signed distances, usage regions."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay

from handover.objects import (
    OBJECT_IDS,
    S0_IDS,
    S1_IDS,
    ObjectModel,
    UnknownObjectError,
    load_object,
)
from handover.objects import catalogue
from handover.objects.designs import DESIGNS
from handover.objects.generate import DEFAULT_OUT_DIR, generate
from handover.types import ObjectPointCloud

REPO_MODELS = Path(__file__).resolve().parents[2] / "models" / "objects"

# true-to-life overall extents (x, y, z) in mm that the designs must keep (+-8 %)
EXPECTED_EXTENTS_MM = {
    "bottle": (65, 65, 210),
    "bowl": (155, 155, 62),
    "can": (66, 66, 115),
    "cup": (115, 83, 95),
    "dispenser": (85, 60, 195),
    "eyeglasses": (140, 132, 41),
    "game_controller": (152, 103, 61),
    "headphones": (211, 141, 70),
    "binoculars": (145, 114, 47),
    "drill": (248, 78, 220),
    "hammer": (314, 105, 28),
    "knife": (221, 28, 16),
    "pincer": (179, 74, 14),
    "scissors": (196, 71, 7),
    "screwdriver": (205, 32, 28),
    "toothbrush": (190, 15, 16),
}
# objects whose COM lies inside their material (the others are hollow or open loops)
SOLID_IDS = ("bottle", "can", "dispenser", "binoculars", "drill", "hammer", "knife", "screwdriver", "toothbrush")


@pytest.fixture(scope="module")
def objects() -> dict[str, ObjectModel]:
    return {oid: load_object(oid) for oid in OBJECT_IDS}


def test_ids_and_sets():
    assert OBJECT_IDS == S0_IDS + S1_IDS
    assert S0_IDS == ("bottle", "bowl", "can", "cup", "dispenser", "eyeglasses", "game_controller", "headphones")
    assert S1_IDS == ("binoculars", "drill", "hammer", "knife", "pincer", "scissors", "screwdriver", "toothbrush")
    assert tuple(DESIGNS) == OBJECT_IDS
    for oid in OBJECT_IDS:
        assert load_object(oid).object_set == ("S0" if oid in S0_IDS else "S1")
        assert load_object(oid) is load_object(oid)  # cached


def test_unknown_id_lists_valid_ids():
    with pytest.raises(UnknownObjectError) as info:
        load_object("spoon")
    assert isinstance(info.value, ValueError)
    msg = str(info.value)
    assert "'spoon'" in msg
    for oid in OBJECT_IDS:
        assert oid in msg


def test_generated_files_are_up_to_date(tmp_path):
    generate(tmp_path)
    for oid in OBJECT_IDS:
        for ext in ("sdf", "obj", "json"):
            fresh = (tmp_path / oid / f"{oid}.{ext}").read_bytes()
            committed = REPO_MODELS / oid / f"{oid}.{ext}"
            assert committed.is_file(), f"{committed} missing: run python -m handover.objects.generate"
            assert committed.read_bytes() == fresh, f"{committed} is stale: run python -m handover.objects.generate"
    assert DEFAULT_OUT_DIR == REPO_MODELS
    total = sum(p.stat().st_size for p in REPO_MODELS.rglob("*") if p.is_file())
    assert total < 5e6


def test_round_parts_are_round_in_the_contact_simulation():
    """Drake meshes a rigid hydroelastic cylinder with ceil(2 pi r / hint) vertices round
    and a capsule with floor(2 pi r / hint): every cylinder and capsule of every object
    gets at least 12, the least its planning mesh has (a 4 mm hint made a 6 mm
    screwdriver shaft a pentagon that rolled between the pads)."""
    import math
    import xml.etree.ElementTree as ET

    rounding = {"cylinder": math.ceil, "capsule": math.floor, "sphere": math.floor}
    checked = set()
    for oid in OBJECT_IDS:
        root = ET.parse(REPO_MODELS / oid / f"{oid}.sdf").getroot()
        for collision in root.iter("collision"):
            shape = next(iter(collision.find("geometry")))
            if shape.tag not in rounding:
                continue
            hints = [float(e.text) for e in collision.iter() if e.tag.endswith("mesh_resolution_hint")]
            assert len(hints) == 1, f"{oid}: {collision.get('name')} has no mesh resolution hint"
            segments = rounding[shape.tag](2 * math.pi * float(shape.find("radius").text) / hints[0])
            assert segments >= 12, f"{oid}: {collision.get('name')} is a {segments}-gon in the contact simulation"
            checked.add(shape.tag)
    assert {"cylinder", "capsule"} <= checked


def test_models_dir_env_var(tmp_path, monkeypatch):
    generate(tmp_path / "objects", ids=["can"])
    monkeypatch.setenv("HANDOVER_MODELS_DIR", str(tmp_path))
    m = load_object("can")
    assert m.sdf_path == (tmp_path / "objects" / "can" / "can.sdf").resolve()
    monkeypatch.delenv("HANDOVER_MODELS_DIR")
    assert load_object("can").sdf_path.parent.parent == REPO_MODELS


def test_sdf_parses_in_drake_and_matches_metadata(objects):
    from pydrake.all import (
        AddMultibodyPlantSceneGraph,
        Box,
        Capsule,
        Cylinder,
        DiagramBuilder,
        Ellipsoid,
        Parser,
        Sphere,
    )

    for oid, m in objects.items():
        text = m.sdf_path.read_text()
        assert "package://" not in text and "drake_models" not in text
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        (model,) = Parser(plant).AddModels(str(m.sdf_path))
        plant.Finalize()
        assert plant.GetModelInstanceName(model) == oid
        body = plant.GetBodyByName(f"{oid}_body", model)
        assert body.default_mass() == pytest.approx(m.mass_kg, rel=1e-6)
        M = body.default_spatial_inertia()
        assert M.IsPhysicallyValid()
        np.testing.assert_allclose(M.get_com(), m.com_O_m, atol=1e-8)
        I_cm = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(I_cm, m.inertia_kg_m2, rtol=1e-6, atol=1e-12)

        inspector = scene_graph.model_inspector()
        ids = plant.GetCollisionGeometriesForBody(body)
        expected = {
            f"{part.name}_{k}": prim for part in m.parts for k, prim in enumerate(part.primitives)
        }
        assert len(ids) == len(expected) == len(m.primitives)
        kinds = {"box": Box, "cylinder": Cylinder, "capsule": Capsule, "sphere": Sphere, "ellipsoid": Ellipsoid}
        for gid in ids:
            name = inspector.GetName(gid).split("::")[-1]
            prim = expected[name]
            shape = inspector.GetShape(gid)
            assert isinstance(shape, kinds[prim.type_name]), (oid, name)
            X = inspector.GetPoseInFrame(gid).GetAsMatrix4()
            np.testing.assert_allclose(X, prim.X_OP, atol=1e-7, err_msg=f"{oid}:{name}")
            props = inspector.GetProximityProperties(gid)
            mu = props.GetProperty("material", "coulomb_friction")
            assert 0.6 <= mu.dynamic_friction() <= 0.8
            assert mu.static_friction() >= mu.dynamic_friction()
            assert props.HasProperty("material", "hunt_crossley_dissipation")
        assert len(plant.GetVisualGeometriesForBody(body)) == 1


def test_mass_properties_physically_valid(objects):
    for oid, m in objects.items():
        assert m.mass_kg == pytest.approx(DESIGNS[oid].mass_kg)
        I = m.inertia_kg_m2
        np.testing.assert_allclose(I, I.T, atol=1e-12)
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0, oid
        assert ev[0] + ev[1] >= ev[2] * (1 - 1e-9), oid  # triangle inequality
        # recompute from the committed mesh at the uniform density
        assert m.mesh.is_watertight and m.mesh.volume > 0, oid
        mp = m.mesh.mass_properties
        rho = m.mass_kg / mp["volume"]
        np.testing.assert_allclose(mp["center_mass"], m.com_O_m, atol=1e-7)
        np.testing.assert_allclose(mp["inertia"] * rho, I, rtol=1e-6, atol=1e-10)


def test_canonical_frame_and_dimensions(objects):
    for oid, m in objects.items():
        ext_mm = m.extents_m * 1e3
        np.testing.assert_allclose(ext_mm, EXPECTED_EXTENTS_MM[oid], rtol=0.08, err_msg=oid)
        assert ext_mm[0] >= ext_mm[1] - 1e-6, f"{oid}: +x must be the longest horizontal extent"
        # exact primitives and mesh both rest on z = 0
        z_min = min(p.bounds_O()[0, 2] for p in m.primitives)
        assert abs(z_min) < 1e-9, oid
        assert 0.0 <= m.bounds_O_m[0, 2] < 1e-4, oid
        # origin at the centre of the footprint
        fp = m.footprint_O_m()
        centre = 0.5 * (fp.min(axis=0) + fp.max(axis=0))
        np.testing.assert_allclose(centre, 0.0, atol=1e-4, err_msg=oid)


def test_rests_stably(objects):
    for oid, m in objects.items():
        fp = m.footprint_O_m()
        assert len(fp) >= 3, f"{oid}: support is degenerate"
        hull = ConvexHull(fp)
        assert hull.volume > 1e-5, f"{oid}: support area {hull.volume * 1e6:.1f} mm^2 too small"
        assert Delaunay(fp).find_simplex(m.com_O_m[:2]) >= 0, f"{oid}: COM outside its footprint"
        assert m.com_O_m[2] > 0


@pytest.mark.parametrize("n", [1024, 8192])
def test_point_cloud(objects, n):
    for oid, m in objects.items():
        pc = m.sample_point_cloud(n, rng=7)
        assert isinstance(pc, ObjectPointCloud) and pc.object_id == oid
        assert pc.points_O_m.shape == (n, 3) and pc.normals_O.shape == (n, 3)
        assert pc.labels.shape == (n,) and pc.usage_mask.shape == (n,) and pc.usage_mask.dtype == bool
        np.testing.assert_allclose(np.linalg.norm(pc.normals_O, axis=1), 1.0, atol=1e-9)
        assert pc.part_names == m.part_names
        assert pc.labels.min() >= 0 and pc.labels.max() < len(m.parts)
        np.testing.assert_array_equal(pc.usage_mask, m.part_usage[pc.labels])
        assert pc.usage_mask.any() and not pc.usage_mask.all(), oid
        # on the surface, and the normals point out
        sd = m.signed_distance(pc.points_O_m)
        assert np.abs(sd).max() < 1e-3, oid
        out = m.signed_distance(pc.points_O_m + 1e-3 * pc.normals_O)
        inn = m.signed_distance(pc.points_O_m - 1e-3 * pc.normals_O)
        assert np.mean(out > inn) > 0.97, oid
        # the usage helper agrees with the labels
        np.testing.assert_array_equal(m.is_usage_point(pc.points_O_m), pc.usage_mask)
        # within the mesh's bounds
        assert (pc.points_O_m >= m.bounds_O_m[0] - 1e-9).all() and (pc.points_O_m <= m.bounds_O_m[1] + 1e-9).all()


def test_point_cloud_seeding():
    m = load_object("cup")
    a, b = m.sample_point_cloud(1024, 3), m.sample_point_cloud(1024, 3)
    np.testing.assert_array_equal(a.points_O_m, b.points_O_m)
    np.testing.assert_array_equal(a.labels, b.labels)
    c = m.sample_point_cloud(1024, np.random.default_rng(3))
    np.testing.assert_array_equal(a.points_O_m, c.points_O_m)
    d = m.sample_point_cloud(1024, 4)
    assert not np.array_equal(a.points_O_m, d.points_O_m)
    assert m.sample_point_cloud(5, None).points_O_m.shape == (5, 3)


def test_point_cloud_is_area_uniform():
    # the can's straight body is a known fraction of its surface area
    m = load_object("can")
    pc = m.sample_point_cloud(8192, 0)
    body = m.part_names.index("body")
    tri = m.mesh.triangles
    centroids = tri.mean(axis=1)
    area_frac = m.mesh.area_faces[m.part_labels(centroids) == body].sum() / m.mesh.area
    assert np.mean(pc.labels == body) == pytest.approx(area_frac, abs=0.02)


@pytest.mark.parametrize("bad", [0, -5])
def test_point_cloud_bad_count(bad):
    with pytest.raises(ValueError, match="n_points"):
        load_object("bottle").sample_point_cloud(bad)


def test_point_cloud_fast(objects):
    for m in objects.values():
        m.sample_point_cloud(16, 0)  # warm the caches
    worst = 0.0
    for m in objects.values():
        t0 = time.perf_counter()
        m.sample_point_cloud(8192, 1)
        worst = max(worst, time.perf_counter() - t0)
    assert worst < 0.15, f"8192 points took {worst:.3f} s"


def test_signed_distance_inside_outside(objects):
    for oid, m in objects.items():
        # each primitive's centre is inside the object
        centres = np.array([p.X_OP[:3, 3] for p in m.primitives])
        assert (m.signed_distance(centres) < 0).all(), oid
        # far away points are outside at about their distance
        far = np.array([[1.0, 0.0, 0.0], [0.0, 0.3, 2.0], [-0.5, -0.5, 0.1]])
        sd = m.signed_distance(far)
        lo, hi = m.bounds_O_m
        to_box = np.linalg.norm(np.maximum(np.maximum(lo - far, far - hi), 0.0), axis=1)
        to_vertex = np.linalg.norm(far[:, None, :] - m.mesh.vertices[None], axis=2).min(axis=1)
        assert (sd >= to_box - 1e-9).all() and (sd <= to_vertex + 2e-6).all(), oid  # vertices rounded to 1 um
        assert m.signed_distance(np.array([0.0, 0.0, -0.01]))[0] > 0  # below the table
    for oid in SOLID_IDS:
        assert objects[oid].signed_distance(objects[oid].com_O_m)[0] < 0, oid
    # the mug and bowl are hollow: their COM lies in the empty inside
    assert objects["cup"].signed_distance(np.array([0.0, 0.0, 0.05]))[0] > 0.02
    assert objects["bowl"].signed_distance(np.array([0.0, 0.0, 0.03]))[0] > 0.01


def test_usage_regions(objects):
    expected = {
        "bottle": {"body"}, "bowl": {"bottom", "lower_wall"}, "can": {"body"}, "cup": {"handle"},
        "dispenser": {"body"}, "eyeglasses": {"left_temple", "right_temple"}, "game_controller": {"grips"},
        "headphones": {"headband"}, "binoculars": {"barrels"}, "drill": {"grip"}, "hammer": {"handle"},
        "knife": {"handle"}, "pincer": {"handles"}, "scissors": {"finger_loops"}, "screwdriver": {"handle"},
        "toothbrush": {"handle"},
    }
    for oid, m in objects.items():
        assert set(m.usage_part_names) == expected[oid], oid
        assert len(m.usage_primitives) == sum(len(p.primitives) for p in m.parts if p.usage)
    # tools: the usage region is at the -x end, the working end at +x
    for oid in ("knife", "hammer", "screwdriver", "toothbrush", "scissors", "pincer"):
        m = objects[oid]
        pc = m.sample_point_cloud(2048, 0)
        assert pc.points_O_m[pc.usage_mask, 0].mean() < pc.points_O_m[~pc.usage_mask, 0].mean(), oid


def test_thin_parts_are_at_least_2mm(objects):
    for oid, m in objects.items():
        for p in m.primitives:
            d = p.to_dict()
            sizes = d.get("size_m") or d.get("radii_m") and [2 * r for r in d["radii_m"]] or [2 * d["radius_m"]]
            assert min(sizes) >= 2e-3 - 1e-12, (oid, d)


def test_objects_dir_default():
    assert catalogue.objects_dir() == REPO_MODELS or "HANDOVER_MODELS_DIR" in __import__("os").environ
