"""City loading: the bundled Bremen map, a user's own GeoJSON, and every validation error."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from shapely.geometry import Polygon

from pursuit_env import City, CityError, bundled_cities, load_city
from pursuit_env.city import city_from_geojson


def square(x0, y0, x1, y1):
    return [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]]


def building(coords, kind="Polygon"):
    return {
        "type": "Feature",
        "properties": {"kind": "building"},
        "geometry": {"type": kind, "coordinates": coords},
    }


def landmark(name, x, y):
    return {
        "type": "Feature",
        "properties": {"kind": "landmark", "name": name},
        "geometry": {"type": "Point", "coordinates": [x, y]},
    }


def collection(*features, **extra):
    return {"type": "FeatureCollection", "features": list(features), **extra}


def good_collection(**extra):
    return collection(
        building(square(0.4, 0.4, 0.6, 0.6)),
        landmark("home", 0.1, 0.1),
        landmark("work", 0.9, 0.9),
        **extra,
    )


def write(tmp_path, data, name="mycity.geojson"):
    path = tmp_path / name
    path.write_text(json.dumps(data) if not isinstance(data, str) else data, encoding="utf-8")
    return path


# -- the bundled map -------------------------------------------------------------------------
def test_bremen_is_bundled_and_loads():
    assert "bremen" in bundled_cities()
    city = load_city("bremen")
    assert len(city.buildings) == 31
    assert city.landmark_names == tuple("ABCDEFGHIJ")
    assert city.bounds == (0.0, 0.0, 1.0, 1.0)
    # buildings poke slightly past the bounds (y = 1.003), landmarks are free
    assert max(b.bounds[3] for b in city.buildings) > 1.0
    assert city.is_free(city.landmark_xy).all()


def test_city_pickles_and_load_city_passes_a_city_through(square_city):
    clone = pickle.loads(pickle.dumps(square_city))
    assert clone.landmark_names == square_city.landmark_names
    np.testing.assert_array_equal(clone.edges, square_city.edges)
    assert load_city(square_city) is square_city


def test_in_building_and_is_free(square_city):
    pts = np.array([[0.5, 0.5], [0.4, 0.5], [0.1, 0.1], [1.2, 0.5]])
    assert square_city.in_building(pts).tolist() == [True, False, False, False]
    assert square_city.is_free(pts).tolist() == [False, True, True, False]


# -- your own city ---------------------------------------------------------------------------
def test_own_geojson_loads(tmp_path):
    path = write(tmp_path, good_collection())
    city = load_city(path)
    assert city.name == "mycity"
    assert city.landmark_names == ("home", "work")
    assert city.bounds == (0.0, 0.0, 1.0, 1.0)  # no bbox: the unit square
    assert len(city.buildings) == 1
    assert load_city(str(path)).landmark_names == ("home", "work")


def test_bbox_sets_the_bounds(tmp_path):
    data = collection(
        building(square(10, 10, 12, 12)),
        landmark("a", 5, 5),
        landmark("b", 15, 15),
        bbox=[0, 0, 20, 20],
    )
    city = load_city(write(tmp_path, data))
    assert city.bounds == (0.0, 0.0, 20.0, 20.0)


def test_multipolygon_building_is_split(tmp_path):
    mp = [square(0.1, 0.4, 0.2, 0.5), square(0.6, 0.4, 0.7, 0.5)]
    data = collection(
        building(mp, "MultiPolygon"), landmark("a", 0.1, 0.1), landmark("b", 0.9, 0.9)
    )
    assert len(load_city(write(tmp_path, data)).buildings) == 2


def test_a_city_name_from_properties(tmp_path):
    city = load_city(write(tmp_path, good_collection(properties={"name": "Springfield"})))
    assert city.name == "Springfield"


def test_env_runs_on_own_city(tmp_path):
    from pursuit_env import pursuit_v0

    env = pursuit_v0.parallel_env(city=write(tmp_path, good_collection()))
    obs, _ = env.reset(seed=0, options={"runner_start": "home", "runner_goal": "work"})
    assert env.observation_space("runner_0").contains(obs["runner_0"])
    assert env.world.goal_name == "work"


# -- errors ----------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(CityError, match="not found"):
        load_city(tmp_path / "nowhere.geojson")


def test_unreadable_file(tmp_path):
    path = tmp_path / "binary.geojson"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(CityError, match="cannot read"):
        load_city(path)


def test_not_json(tmp_path):
    with pytest.raises(CityError, match="not JSON"):
        load_city(write(tmp_path, "{this is not json"))


def test_not_a_feature_collection(tmp_path):
    with pytest.raises(CityError, match="FeatureCollection"):
        load_city(write(tmp_path, {"type": "Feature", "geometry": None}))
    with pytest.raises(CityError, match="FeatureCollection"):
        load_city(write(tmp_path, [1, 2, 3], "list.geojson"))
    with pytest.raises(CityError, match="features"):
        city_from_geojson({"type": "FeatureCollection"})


def test_unknown_bundled_name():
    with pytest.raises(CityError, match="unknown bundled city 'atlantis'.*bremen"):
        load_city("atlantis")


def test_wrong_type_for_city():
    with pytest.raises(TypeError, match="name, a path or a City"):
        load_city(42)  # type: ignore[arg-type]


def test_self_intersecting_polygon(tmp_path):
    bowtie = [[[0.3, 0.3], [0.6, 0.6], [0.6, 0.3], [0.3, 0.6], [0.3, 0.3]]]
    data = collection(building(bowtie), landmark("a", 0.1, 0.1), landmark("b", 0.9, 0.9))
    with pytest.raises(CityError, match="invalid building polygon.*Self-intersection"):
        load_city(write(tmp_path, data))


def test_empty_polygon(tmp_path):
    flat = [[[0.3, 0.3], [0.6, 0.3], [0.3, 0.3], [0.3, 0.3]]]  # a ring of no area
    data = collection(building(flat), landmark("a", 0.1, 0.1), landmark("b", 0.9, 0.9))
    with pytest.raises(CityError, match="invalid building polygon: Too few points"):
        load_city(write(tmp_path, data))
    empty = collection(building([]), landmark("a", 0.1, 0.1), landmark("b", 0.9, 0.9))
    with pytest.raises(CityError, match="empty"):
        load_city(write(tmp_path, empty, "empty.geojson"))


def test_malformed_geometry(tmp_path):
    data = collection(building([[[0.1]]]), landmark("a", 0.1, 0.1), landmark("b", 0.9, 0.9))
    with pytest.raises(CityError, match="malformed geometry"):
        load_city(write(tmp_path, data))


def test_landmark_inside_a_building(tmp_path):
    data = collection(
        building(square(0.4, 0.4, 0.6, 0.6)), landmark("a", 0.5, 0.5), landmark("b", 0.9, 0.9)
    )
    with pytest.raises(CityError, match="landmark 'a'.*inside building 0"):
        load_city(write(tmp_path, data))


def test_landmark_on_a_building_wall(tmp_path):
    data = collection(
        building(square(0.4, 0.4, 0.6, 0.6)), landmark("a", 0.4, 0.5), landmark("b", 0.9, 0.9)
    )
    with pytest.raises(CityError, match="inside building"):
        load_city(write(tmp_path, data))


def test_landmark_outside_the_bounds(tmp_path):
    data = collection(
        building(square(0.4, 0.4, 0.6, 0.6)), landmark("a", 1.5, 0.5), landmark("b", 0.9, 0.9)
    )
    with pytest.raises(CityError, match="landmark 'a'.*outside the bounds"):
        load_city(write(tmp_path, data))


def test_duplicate_landmark_names(tmp_path):
    data = collection(
        building(square(0.4, 0.4, 0.6, 0.6)), landmark("a", 0.1, 0.1), landmark("a", 0.9, 0.9)
    )
    with pytest.raises(CityError, match="duplicate landmark name 'a'"):
        load_city(write(tmp_path, data))


def test_fewer_than_two_landmarks(tmp_path):
    data = collection(building(square(0.4, 0.4, 0.6, 0.6)), landmark("a", 0.1, 0.1))
    with pytest.raises(CityError, match="at least two landmarks"):
        load_city(write(tmp_path, data))


def test_unknown_feature_kind_and_bad_landmarks(tmp_path):
    road = {
        "type": "Feature",
        "properties": {"kind": "road"},
        "geometry": {"type": "Point", "coordinates": [0, 0]},
    }
    with pytest.raises(CityError, match="kind"):
        load_city(write(tmp_path, collection(road)))
    nameless = {
        "type": "Feature",
        "properties": {"kind": "landmark"},
        "geometry": {"type": "Point", "coordinates": [0.1, 0.1]},
    }
    with pytest.raises(CityError, match="name"):
        load_city(write(tmp_path, collection(nameless), "nameless.geojson"))
    poly_landmark = {
        "type": "Feature",
        "properties": {"kind": "landmark", "name": "x"},
        "geometry": {"type": "Polygon", "coordinates": square(0, 0, 0.1, 0.1)},
    }
    with pytest.raises(CityError, match="Point"):
        load_city(write(tmp_path, collection(poly_landmark), "polylm.geojson"))


@pytest.mark.parametrize(
    ("bbox", "match"),
    [
        ([0, 0, 1], r"bbox must be \[xmin, ymin, xmax, ymax\]"),
        ([0, 0, "x", 1], "four numbers"),
        ([1, 0, 0, 1], "xmin < xmax"),
        ([0, 0, 1, float("inf")], "finite"),
    ],
)
def test_bad_bbox(tmp_path, bbox, match):
    text = json.dumps(good_collection(bbox=bbox)).replace("Infinity", "1e999")
    with pytest.raises(CityError, match=match):
        load_city(write(tmp_path, text))


def test_city_constructor_validates():
    sq = Polygon([(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)])
    bowtie = Polygon([(0.3, 0.3), (0.6, 0.6), (0.6, 0.3), (0.3, 0.6)])
    with pytest.raises(CityError, match="invalid: Self-intersection"):
        City(name="x", buildings=(bowtie,), landmarks={"a": (0.1, 0.1), "b": (0.2, 0.2)})
    with pytest.raises(CityError, match="empty"):
        City(name="x", buildings=(Polygon(),), landmarks={"a": (0.1, 0.1), "b": (0.2, 0.2)})
    with pytest.raises(CityError, match="no buildings"):
        City(name="x", buildings=(), landmarks={"a": (0.1, 0.1), "b": (0.2, 0.2)})
    with pytest.raises(CityError, match="non-finite"):
        City(name="x", buildings=(sq,), landmarks={"a": (float("nan"), 0.1), "b": (0.2, 0.2)})


# -- the kernels' bundle of arrays (pursuit_env.city_arrays) -------------------------------------
def test_city_arrays_bundle_the_kernel_arrays_with_their_own_scratch(square_city):
    from pursuit_env.city_arrays import city_arrays, with_scratch
    from pursuit_env.geometry import segment_blocked

    ca = city_arrays(square_city)
    assert ca.edges is square_city.edges and ca.starts is square_city.building_edge_start
    assert ca.bboxes is square_city.building_bboxes and ca.touches.shape == (len(ca.edges) + 2,)
    other = with_scratch(ca)
    assert other.touches is not ca.touches and other.edges is ca.edges
    # through the centre of the building / along its wall / clear of it
    assert segment_blocked(0.3, 0.5, 0.7, 0.5, ca)
    assert not segment_blocked(0.3, 0.4, 0.7, 0.4, ca)
    assert not segment_blocked(0.1, 0.1, 0.3, 0.9, ca)


def test_city_arrays_name_the_city_whose_arrays_no_kernel_can_use(square_city):
    import dataclasses

    from pursuit_env.city_arrays import city_arrays

    flat = dataclasses.replace(square_city)  # a copy, then bounds of zero area behind its back
    object.__setattr__(flat, "bounds", (0.0, 0.0, 1.0, 0.0))
    with pytest.raises(CityError, match="city 'square'.*zero or non-finite area"):
        city_arrays(flat)
    bad = dataclasses.replace(square_city)
    edges = bad.edges.copy()
    edges[0, 0] = np.nan
    object.__setattr__(bad, "edges", edges)
    with pytest.raises(CityError, match="city 'square'.*non-finite"):
        city_arrays(bad)
