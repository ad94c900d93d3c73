"""City maps: buildings as shapely polygons, named landmarks and the map's bounds.

A city is loaded from a GeoJSON ``FeatureCollection``:

* buildings: ``Polygon`` or ``MultiPolygon`` features with ``properties.kind == "building"``;
* landmarks: ``Point`` features with ``properties.kind == "landmark"`` and a unique
  ``properties.name``;
* bounds: the collection's ``bbox`` member ``[xmin, ymin, xmax, ymax]`` when given, else the
  unit square.  Agents stay inside the bounds; buildings may poke slightly past them.

``load_city("bremen")`` loads the bundled map of the paper (31 buildings, landmarks A-J).
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon, shape
from shapely.validation import explain_validity

from pursuit_env.errors import PursuitEnvError

__all__ = ["City", "CityError", "UnknownLandmarkError", "load_city", "bundled_cities"]

_BUNDLED_SUFFIX = ".geojson"


class CityError(PursuitEnvError, ValueError):
    """A city map that cannot be loaded or is not a valid map."""


class UnknownLandmarkError(PursuitEnvError, KeyError):
    """A landmark name the city does not have (the message lists the city's landmarks)."""


@dataclass(frozen=True, eq=False)
class City:
    """A static polygonal map.

    Attributes
    ----------
    name:
        Human-readable name (``"bremen"`` for the bundled map).
    buildings:
        Obstacles, each a valid shapely ``Polygon`` (multipolygons are split into parts).
    landmarks:
        Named points agents start from and head to, ``{name: (x, y)}``, in file order.
    bounds:
        ``(xmin, ymin, xmax, ymax)``: the region agents must stay in.

    The derived numpy arrays (``edges``, ``building_edge_start``, ``building_bboxes``,
    ``landmark_xy``) feed the compiled geometry kernels in :mod:`pursuit_env.geometry`.
    A ``City`` holds no prepared geometries, so it pickles (SuperSuit copies envs by pickle).
    """

    name: str
    buildings: tuple[Polygon, ...]
    landmarks: dict[str, tuple[float, float]]
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0)
    edges: np.ndarray = field(init=False, repr=False)
    building_edge_start: np.ndarray = field(init=False, repr=False)
    building_bboxes: np.ndarray = field(init=False, repr=False)
    landmark_names: tuple[str, ...] = field(init=False, repr=False)
    landmark_xy: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _validate(self)
        edges: list[np.ndarray] = []
        starts = [0]
        for poly in self.buildings:
            for ring in (poly.exterior, *poly.interiors):
                xy = np.asarray(ring.coords, dtype=np.float64)
                edges.append(np.hstack([xy[:-1], xy[1:]]))
            starts.append(
                starts[-1] + sum(len(r.coords) - 1 for r in (poly.exterior, *poly.interiors))
            )
        edge_arr = np.vstack(edges) if edges else np.zeros((0, 4))
        bboxes = np.array([p.bounds for p in self.buildings], dtype=np.float64).reshape(-1, 4)
        names = tuple(self.landmarks)
        set_ = object.__setattr__
        set_(self, "edges", np.ascontiguousarray(edge_arr))
        set_(self, "building_edge_start", np.asarray(starts, dtype=np.int64))
        set_(self, "building_bboxes", np.ascontiguousarray(bboxes))
        set_(self, "landmark_names", names)
        set_(self, "landmark_xy", np.array([self.landmarks[n] for n in names], dtype=np.float64))
        for arr in (self.edges, self.building_edge_start, self.building_bboxes, self.landmark_xy):
            arr.setflags(write=False)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # numpy does not pickle the WRITEABLE flag: restore read-only arrays, or every compiled
        # kernel would be recompiled for writable arrays after unpickling (a new numba type)
        self.__dict__.update(state)
        for arr in (self.edges, self.building_edge_start, self.building_bboxes, self.landmark_xy):
            arr.setflags(write=False)

    # -- queries ------------------------------------------------------------------------------
    def landmark(self, name: str) -> np.ndarray:
        """Position of landmark ``name`` as a float64 array ``(2,)``; an unknown name raises
        :class:`UnknownLandmarkError` (a ``KeyError``) naming the valid ones."""
        try:
            return np.array(self.landmarks[name], dtype=np.float64)
        except KeyError:
            raise UnknownLandmarkError(
                f"unknown landmark {name!r} in city {self.name!r}; "
                f"known landmarks: {', '.join(self.landmark_names)}"
            ) from None

    def in_bounds(self, points: np.ndarray) -> np.ndarray:
        """Vectorized: is each point of ``points`` (..., 2) inside the closed bounds?"""
        p = np.asarray(points, dtype=np.float64)
        x0, y0, x1, y1 = self.bounds
        return (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)

    def in_building(self, points: np.ndarray) -> np.ndarray:
        """Vectorized: is each point strictly inside some building (boundary counts as free)?"""
        p = np.asarray(points, dtype=np.float64)
        flat = p.reshape(-1, 2)
        pts = shapely.points(flat)
        inside = np.zeros(len(flat), dtype=bool)
        for poly in self.buildings:
            inside |= shapely.contains_properly(poly, pts)
        return inside.reshape(p.shape[:-1])

    def is_free(self, points: np.ndarray) -> np.ndarray:
        """Vectorized: in bounds and not strictly inside a building."""
        return self.in_bounds(points) & ~self.in_building(points)

    @functools.cached_property
    def footprint(self) -> shapely.Geometry:
        """Union of all buildings (for rendering and independent checks), computed once."""
        return shapely.union_all(list(self.buildings))

    def __repr__(self) -> str:
        return (
            f"City(name={self.name!r}, buildings={len(self.buildings)}, "
            f"landmarks={list(self.landmark_names)}, bounds={self.bounds})"
        )


def _validate(city: City) -> None:
    if not city.buildings:
        raise CityError(f"city {city.name!r} has no buildings")
    for i, poly in enumerate(city.buildings):
        if not isinstance(poly, Polygon):
            raise CityError(
                f"building {i} of {city.name!r} is a {type(poly).__name__}, not a Polygon"
            )
        if poly.is_empty:
            raise CityError(f"building {i} of {city.name!r} is an empty polygon")
        if not poly.is_valid:
            raise CityError(f"building {i} of {city.name!r} is invalid: {explain_validity(poly)}")
        if poly.area <= 0.0:
            raise CityError(f"building {i} of {city.name!r} is an empty polygon (zero area)")
    x0, y0, x1, y1 = city.bounds
    if not all(np.isfinite(city.bounds)) or not (x0 < x1 and y0 < y1):
        raise CityError(
            f"bounds of {city.name!r} must be finite with xmin < xmax, ymin < ymax: {city.bounds}"
        )
    if len(city.landmarks) < 2:
        raise CityError(
            f"city {city.name!r} needs at least two landmarks, has {len(city.landmarks)}"
        )
    for name, (x, y) in city.landmarks.items():
        if not (np.isfinite(x) and np.isfinite(y)):
            raise CityError(f"landmark {name!r} of {city.name!r} has non-finite coordinates")
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise CityError(f"landmark {name!r} at ({x}, {y}) is outside the bounds {city.bounds}")
        for i, poly in enumerate(city.buildings):
            if poly.covers(Point(x, y)):
                raise CityError(f"landmark {name!r} at ({x}, {y}) is inside building {i}")


def bundled_cities() -> list[str]:
    """Names of the maps shipped with the package (``load_city(name)`` accepts them)."""
    folder = resources.files("pursuit_env") / "data"
    return sorted(
        p.name[: -len(_BUNDLED_SUFFIX)]
        for p in folder.iterdir()
        if p.name.endswith(_BUNDLED_SUFFIX)
    )


def load_city(name_or_path: str | os.PathLike[str] | City) -> City:
    """Load a city: a bundled name (``"bremen"``), a path to a GeoJSON file, or a ``City``.

    Raises
    ------
    CityError
        For a missing, unreadable or non-GeoJSON file, an unknown bundled name, or a map that
        fails validation (invalid or empty polygons, bad landmarks, bad bounds).
    """
    if isinstance(name_or_path, City):
        return name_or_path
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"city must be a name, a path or a City, got {type(name_or_path).__name__}")
    text = os.fspath(name_or_path)
    path = Path(text)
    looks_like_path = path.suffix != "" or os.sep in text or "/" in text
    if not looks_like_path:
        bundled = resources.files("pursuit_env") / "data" / f"{text}{_BUNDLED_SUFFIX}"
        if not bundled.is_file():
            raise CityError(
                f"unknown bundled city {text!r}; bundled cities: {', '.join(bundled_cities())} "
                "(or pass a path to a GeoJSON file)"
            )
        return city_from_geojson(json.loads(bundled.read_text(encoding="utf-8")), default_name=text)
    if not path.is_file():
        raise CityError(f"city file not found: {text}")
    try:
        raw = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CityError(f"cannot read city file {text}: {exc}") from exc
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise CityError(f"city file {text} is not JSON: {exc}") from exc
    return city_from_geojson(data, default_name=path.stem)


def city_from_geojson(data: Any, default_name: str = "city") -> City:
    """Build a :class:`City` from a parsed GeoJSON ``FeatureCollection`` (see module docstring)."""
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise CityError("a city must be a GeoJSON FeatureCollection (top-level 'type')")
    features = data.get("features")
    if not isinstance(features, list):
        raise CityError("GeoJSON FeatureCollection has no 'features' list")
    name = str((data.get("properties") or {}).get("name", default_name))
    buildings: list[Polygon] = []
    landmarks: dict[str, tuple[float, float]] = {}
    for i, feat in enumerate(features):
        if not isinstance(feat, dict) or not isinstance(feat.get("geometry"), dict):
            raise CityError(f"feature {i} is not a GeoJSON Feature with a geometry")
        props = feat.get("properties") or {}
        kind = props.get("kind")
        try:
            geom = shape(feat["geometry"])
        except Exception as exc:  # shapely raises several types for malformed geometry
            raise CityError(f"feature {i}: malformed geometry: {exc}") from exc
        if kind == "building":
            if isinstance(geom, Polygon):
                parts = [geom]
            elif isinstance(geom, MultiPolygon):
                parts = list(geom.geoms)
            else:
                raise CityError(
                    f"feature {i}: a building must be a Polygon or MultiPolygon, got {geom.geom_type}"
                )
            for part in parts:
                # validity first: a self-intersecting bow-tie has zero signed area too
                if part.is_empty:
                    raise CityError(f"feature {i}: building polygon is empty")
                if not part.is_valid:
                    raise CityError(
                        f"feature {i}: invalid building polygon: {explain_validity(part)}"
                    )
                if part.area <= 0:
                    raise CityError(f"feature {i}: building polygon is empty (zero area)")
                buildings.append(shapely.normalize(part))
        elif kind == "landmark":
            if not isinstance(geom, Point):
                raise CityError(f"feature {i}: a landmark must be a Point, got {geom.geom_type}")
            lname = props.get("name")
            if not isinstance(lname, str) or not lname:
                raise CityError(f"feature {i}: a landmark needs a non-empty string 'name'")
            if lname in landmarks:
                raise CityError(f"duplicate landmark name {lname!r}")
            landmarks[lname] = (float(geom.x), float(geom.y))
        else:
            raise CityError(
                f"feature {i}: properties.kind must be 'building' or 'landmark', got {kind!r}"
            )
    bbox = data.get("bbox")
    if bbox is None:
        bounds = (0.0, 0.0, 1.0, 1.0)
    else:
        if not (isinstance(bbox, list) and len(bbox) == 4):
            raise CityError(f"bbox must be [xmin, ymin, xmax, ymax], got {bbox!r}")
        try:
            bounds = tuple(float(v) for v in bbox)  # type: ignore[assignment]
        except (TypeError, ValueError) as exc:
            raise CityError(f"bbox must hold four numbers, got {bbox!r}") from exc
    return City(name=name, buildings=tuple(buildings), landmarks=landmarks, bounds=bounds)
