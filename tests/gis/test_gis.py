"""GIS outputs (issue 16 item 3): the local CRS, GeoTIFF, GeoJSON contours and tracks."""

import csv
import json
import sys

import numpy as np
import pytest

from quietsky import gis
from quietsky.compose import record_episode, resolve_policy
from quietsky.geometry import haversine_m
from quietsky.network import build_network
from quietsky.scenario import load_scenario, parse_scenario
from quietsky.units import FT_TO_M
from quietsky.viz import noise_map as nm
from quietsky.viz.trajectory import Trajectory
from tests.builders import scenario_toml

warnings_pyproj = pytest.mark.filterwarnings("ignore:You will likely lose:UserWarning")


@pytest.fixture(scope="module")
def lakeside_net():
    return build_network(load_scenario("lakeside"))


@pytest.fixture(scope="module")
def two_routes():
    """A north-south and an east-west route (the projection's error differs by bearing)."""
    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (9000.0, 0.0), "C": (4000.0, -5000.0), "D": (4000.0, 6000.0)},
        {
            "AB": ("A", "B", (0.0, 0.0), (9000.0, 0.0)),
            "CD": ("C", "D", (4000.0, -5000.0), (4000.0, 6000.0)),
        },
        {"AB": ["AB"], "CD": ["CD"]},
        [("AB", 0.0), ("CD", 20.0), ("AB", 60.0)],
    )
    net = build_network(parse_scenario(text, "two.toml"))
    traj, _ = record_episode(
        net, resolve_policy("always-climb", net), 1, policy_name="always-climb"
    )
    return net, traj


@pytest.fixture(scope="module")
def grid(two_routes):
    net, traj = two_routes
    return nm.compute_grid(traj, net, 250.0)


def _points(net):
    """Every vertiport and waypoint, and the corners of the noise grid's area."""
    sc = net.scenario
    lat = [v.lat_deg for v in sc.vertiports] + [lk.start_lat_deg for lk in sc.links]
    lon = [v.lon_deg for v in sc.vertiports] + [lk.start_lon_deg for lk in sc.links]
    lo, hi = nm._bounds(net, 2000.0)
    cx, cy = np.array([lo[0], hi[0], lo[0], hi[0]]), np.array([lo[1], lo[1], hi[1], hi[1]])
    clat, clon = net.projection.to_latlon(cx, cy)
    return np.concatenate([lat, clat]), np.concatenate([lon, clon])


# -- the local CRS ---------------------------------------------------------------------------------


@warnings_pyproj
@pytest.mark.parametrize("which", ["sa_net", "lakeside_net"])
def test_pyproj_crs_reproduces_our_projection(which, request):
    pyproj = pytest.importorskip("pyproj")
    net = request.getfixturevalue(which)
    lat, lon = _points(net)
    x, y = net.projection.to_xy(lat, lon)
    by_proj = pyproj.CRS.from_proj4(gis.crs_proj(net.projection))
    by_wkt = pyproj.CRS.from_wkt(gis.crs_wkt(net.projection))
    assert by_wkt.equals(by_proj)
    for crs in (by_proj, by_wkt):
        # to EPSG:4326 through PROJ's null ("ballpark") datum shift: the scenario's numbers
        to_geo = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
        glon, glat = to_geo.transform(x, y)
        assert np.abs(glat - lat).max() < 1e-9 and np.abs(glon - lon).max() < 1e-9
        fx, fy = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
        assert np.hypot(fx - x, fy - y).max() < 1e-6


@pytest.mark.parametrize(
    "name, max_rel, max_abs_m, link",
    [("south-austin", 0.003047, 23.47, "BCPP"), ("lakeside", -0.002913, -18.33, "EACT")],
)
def test_projection_error_against_wgs84(name, max_rel, max_abs_m, link, sa_net, lakeside_net):
    """The numbers the README quotes; the error is the sphere's, bounded by its scales."""
    pytest.importorskip("pyproj")
    net = sa_net if name == "south-austin" else lakeside_net
    e = gis.projection_error(net)
    print(e)
    assert e["links_max_rel"] == pytest.approx(max_rel, abs=1e-6)
    assert e["links_max_abs_m"] == pytest.approx(max_abs_m, abs=0.01)
    assert e["links_max_abs_link"] == link
    assert e["sphere_max_rel"] < 1e-5  # the projection itself, against its own sphere
    lo = min(1 / e["north_scale"], 1 / e["east_scale"]) - 1
    hi = max(1 / e["north_scale"], 1 / e["east_scale"]) - 1
    assert lo - 1e-5 < e["pairs_max_rel"] < hi + 1e-5
    m, n = gis.radii_of_curvature_m(0.0)
    assert n == pytest.approx(gis.WGS84_A_M) and m == pytest.approx(6_335_439.327, abs=1e-3)


def test_trajectory_metadata_carries_the_crs(two_routes, tmp_path):
    net, traj = two_routes
    meta = Trajectory.load(traj.save(tmp_path / "t.traj.npz")).meta["projection"]
    assert meta["crs_proj"] == gis.crs_proj(net.projection)
    assert meta["crs_wkt"] == gis.crs_wkt(net.projection)
    assert (meta["lat0_deg"], meta["lon0_deg"]) == (
        net.projection.lat0_deg,
        net.projection.lon0_deg,
    )


# -- GeoTIFF ---------------------------------------------------------------------------------------


def _expected_corner(grid):
    west = grid.x_m[0] - grid.grid_m / 2
    north = grid.y_m[-1] + grid.grid_m / 2
    return west, north


def test_geotiff_read_back_with_tifffile(two_routes, grid, tmp_path):
    tifffile = pytest.importorskip("tifffile")
    net, _ = two_routes
    path = nm.write_geotiff(grid, net, tmp_path / "g.tif", "L_Aeq,1h")
    with tifffile.TiffFile(path) as tf:
        values = tf.asarray()
        geo = tf.geotiff_metadata
    assert values.shape == grid.leq_db.shape and values.dtype == np.float32
    assert np.array_equal(values, grid.leq_db[::-1].astype(np.float32))  # row 0 = north
    assert list(geo["ModelPixelScale"][:2]) == [grid.grid_m, grid.grid_m]
    tie = geo["ModelTiepoint"]
    assert list(tie[:3]) == [0, 0, 0] and tuple(tie[3:5]) == pytest.approx(_expected_corner(grid))
    assert int(geo["ProjCoordTransGeoKey"]) == 12  # azimuthal equidistant
    assert int(geo["GTRasterTypeGeoKey"]) == 1  # pixel is area
    assert geo["ProjCenterLatGeoKey"] == net.projection.lat0_deg
    assert geo["ProjCenterLongGeoKey"] == net.projection.lon0_deg
    assert geo["GeogSemiMajorAxisGeoKey"] == geo["GeogSemiMinorAxisGeoKey"] == 6_371_000.0


@warnings_pyproj
def test_geotiff_georeferencing_read_by_gdal(two_routes, grid, tmp_path):
    """GDAL (rasterio) finds our CRS, pixel size and corners; each pixel centre is its
    receiver's latitude and longitude."""
    rasterio = pytest.importorskip("rasterio")
    pyproj = pytest.importorskip("pyproj")
    net, _ = two_routes
    path = nm.write_geotiff(grid, net, tmp_path / "g.tif", "L_Aeq,1h")
    with rasterio.open(path) as src:
        crs = pyproj.CRS.from_wkt(src.crs.to_wkt())
        assert crs.equals(pyproj.CRS.from_proj4(gis.crs_proj(net.projection)))
        assert (src.width, src.height) == (grid.x_m.size, grid.y_m.size)
        t = src.transform
        assert (t.a, t.e, t.b, t.d) == (grid.grid_m, -grid.grid_m, 0.0, 0.0)
        west, north = _expected_corner(grid)
        half = grid.grid_m / 2
        assert abs(src.bounds.left - west) < half and abs(src.bounds.top - north) < half
        assert abs(src.bounds.right - (grid.x_m[-1] + half)) < half
        assert abs(src.bounds.bottom - (grid.y_m[0] - half)) < half
        assert src.units == ("dB(A)",)
        values = src.read(1)
        rows, cols = np.array([0, 3, src.height - 1]), np.array([0, 7, src.width - 1])
        xs, ys = rasterio.transform.xy(t, rows, cols)  # pixel centres
    assert np.array_equal(values, grid.leq_db[::-1].astype(np.float32))
    to_geo = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    lon, lat = to_geo.transform(np.asarray(xs), np.asarray(ys))
    rlat, rlon = net.projection.to_latlon(grid.x_m[cols], grid.y_m[::-1][rows])
    assert np.abs(lat - rlat).max() < 1e-9 and np.abs(lon - rlon).max() < 1e-9


# -- contours --------------------------------------------------------------------------------------


def _inside(rings, lon, lat) -> bool:
    from matplotlib.path import Path

    def hit(ring):
        return Path(np.asarray(ring)).contains_point((lon, lat))

    return hit(rings[0]) and not any(hit(h) for h in rings[1:])


def _signed_area(ring) -> float:
    r = np.asarray(ring)
    return 0.5 * float(np.sum(r[:-1, 0] * r[1:, 1] - r[1:, 0] * r[:-1, 1]))


def test_contours_geojson(two_routes, grid, tmp_path):
    net, _ = two_routes
    path = nm.write_contours(grid, net, tmp_path / "c.geojson", "always-climb")
    fc = json.loads(path.read_text())
    assert fc["type"] == "FeatureCollection" and fc["features"]
    levels = [f["properties"]["level_db"] for f in fc["features"]]
    assert levels == sorted(levels) and levels[0] == nm.CONTOUR_FROM_DB
    assert set(np.diff(levels)) <= {nm.CONTOUR_STEP_DB}
    lat_g, lon_g = net.projection.to_latlon(*np.meshgrid(grid.x_m, grid.y_m))
    for f in fc["features"]:
        assert f["geometry"]["type"] == "MultiPolygon" and f["properties"]["policy"]
        for polygon in f["geometry"]["coordinates"]:
            for k, ring in enumerate(polygon):
                r = np.asarray(ring)
                assert r.shape[1] == 2 and len(r) >= 4 and np.array_equal(r[0], r[-1])
                # [lon, lat] (RFC 7946), inside the grid's area (Austin: lon -97.x, lat 30.x)
                assert lon_g.min() - 1e-6 <= r[:, 0].min() and r[:, 0].max() <= lon_g.max() + 1e-6
                assert lat_g.min() - 1e-6 <= r[:, 1].min() and r[:, 1].max() <= lat_g.max() + 1e-6
                assert (_signed_area(ring) > 0) == (k == 0)  # exterior anticlockwise
    # the loudest receiver is inside the top level's area; the quietest outside the lowest's
    iy, ix = np.unravel_index(np.argmax(grid.leq_db), grid.leq_db.shape)
    top = fc["features"][-1]["geometry"]["coordinates"]
    assert any(_inside(p, lon_g[iy, ix], lat_g[iy, ix]) for p in top)
    iy, ix = np.unravel_index(np.argmin(grid.leq_db), grid.leq_db.shape)
    assert grid.leq_db[iy, ix] < levels[0]
    low = fc["features"][0]["geometry"]["coordinates"]
    assert not any(_inside(p, lon_g[iy, ix], lat_g[iy, ix]) for p in low)


def test_noise_map_writes_gis_files_and_skips_geotiff_without_tifffile(
    two_routes, tmp_path, monkeypatch
):
    net, traj = two_routes
    summary = nm.noise_map(traj, net, tmp_path / "a", 500.0, compare=traj)
    names = {"local_crs.wkt", "noise_contours.geojson", "noise_contours_compare.geojson"}
    if "geotiff_skipped" not in summary:
        names |= {"noise_grid.tif", "noise_grid_compare.tif", "noise_grid_difference.tif"}
    assert names == set(summary["gis_files"])
    assert all((tmp_path / "a" / n).exists() for n in names)
    on_disk = json.loads((tmp_path / "a" / "noise_map.json").read_text())
    assert on_disk["map"]["projection"]["crs_proj"] == gis.crs_proj(net.projection)
    assert (tmp_path / "a" / "local_crs.wkt").read_text().strip() == gis.crs_wkt(net.projection)
    monkeypatch.setitem(sys.modules, "tifffile", None)  # as if not installed
    summary = nm.noise_map(traj, net, tmp_path / "b", 500.0)
    assert "quietsky[gis]" in summary["geotiff_skipped"]
    assert not list((tmp_path / "b").glob("*.tif"))
    with pytest.raises(gis.GisDependencyError, match=r"needs tifffile.*quietsky\[gis\]"):
        gis.geotiff_bytes(np.zeros((2, 2)), 0.0, 0.0, 1.0, net.projection)


# -- trajectories ----------------------------------------------------------------------------------


def _origin_and_destination(net, route_od: str):
    sc = net.scenario
    route = sc.routes[sc.route_index[route_od]]
    stops = sc.route_vertiports(route)
    vp = {v.id: v for v in sc.vertiports}
    return vp[stops[0]], vp[stops[-1]]


def test_export_trajectory_csv_round_trip(two_routes, tmp_path, run_cli):
    net, traj = two_routes
    src = traj.save(tmp_path / "t.traj.npz")
    out = tmp_path / "t.csv"
    r = run_cli("export", "trajectory", src, "--out", out)
    assert r.returncode == 0
    assert "3 aircraft" in r.stdout
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == gis.TRAJECTORY_COLUMNS and len(rows) == traj.step.size
    lat = np.array([float(r["lat_deg"]) for r in rows])
    lon = np.array([float(r["lon_deg"]) for r in rows])
    x, y = net.projection.to_xy(lat, lon)
    order = np.lexsort((traj.step, traj.ac))
    assert np.hypot(x - traj.x_m[order], y - traj.y_m[order]).max() < 0.05  # 7 decimals
    alt_m = np.array([float(r["alt_m"]) for r in rows])
    alt_ft = np.array([float(r["alt_ft"]) for r in rows])
    assert np.allclose(alt_ft * FT_TO_M, alt_m, atol=0.05)
    times = np.array([float(r["time_s"]) for r in rows])
    assert np.allclose(times, traj.step[order] * traj.dt_s)
    for ac_id, od in zip(traj.meta["aircraft"], traj.meta["routes"]):
        fly = [r for r in rows if r["aircraft"] == ac_id and r["airborne"] == "1"]
        origin, dest = _origin_and_destination(net, od)
        first, last = fly[0], fly[-1]
        d0 = haversine_m(
            float(first["lat_deg"]), float(first["lon_deg"]), origin.lat_deg, origin.lon_deg
        )
        d1 = haversine_m(float(last["lat_deg"]), float(last["lon_deg"]), dest.lat_deg, dest.lon_deg)
        assert d0 < origin.zone_radius_m and d1 < net.scenario.separation.goal_distance_m
        assert {r["layer_ft"] for r in fly} <= {f"{z:g}" for z in net.scenario.layers_ft}


def test_export_trajectory_geojson(two_routes, tmp_path, run_cli):
    net, traj = two_routes
    src = traj.save(tmp_path / "t.traj.npz")
    out = tmp_path / "t.json"
    assert run_cli("export", "trajectory", src, "--format", "geojson", "--out", out).returncode == 0
    fc = json.loads(out.read_text())
    assert fc["type"] == "FeatureCollection" and len(fc["features"]) == 3
    for f in fc["features"]:
        g, p = f["geometry"], f["properties"]
        assert g["type"] == "LineString" and len(g["coordinates"]) == len(p["times_s"])
        assert len(p["layers"]) == len(p["times_s"]) and np.all(np.diff(p["times_s"]) > 0)
        lon, lat, alt = np.asarray(g["coordinates"]).T
        assert lon.min() > -98 and lon.max() < -97 and lat.min() > 30 and lat.max() < 31
        assert alt.max() == pytest.approx(net.layers_m[-1], abs=0.1)  # always-climb: the top
        origin, dest = _origin_and_destination(net, p["route"])
        assert haversine_m(lat[0], lon[0], origin.lat_deg, origin.lon_deg) < origin.zone_radius_m
        goal_m = net.scenario.separation.goal_distance_m  # done with less than this to go
        assert haversine_m(lat[-1], lon[-1], dest.lat_deg, dest.lon_deg) < goal_m
        k = traj.meta["aircraft"].index(p["aircraft"])
        steps, track = traj.aircraft_track(k)
        x, y = net.projection.to_xy(lat, lon)
        assert np.hypot(x - track[:, 0], y - track[:, 1]).max() < 0.05
        assert np.allclose(p["times_s"], steps * traj.dt_s)


def test_export_trajectory_bad_input(two_routes, tmp_path, run_cli):
    _, traj = two_routes
    good = traj.save(tmp_path / "t.traj.npz").read_bytes()
    cut = tmp_path / "cut.traj.npz"
    cut.write_bytes(good[: len(good) // 2])
    r = run_cli("export", "trajectory", cut, "--out", tmp_path / "o.csv")
    assert r.returncode == 2
    assert "not a readable quietsky trajectory" in r.stderr
    assert not (tmp_path / "o.csv").exists()
    missing = tmp_path / "nothing.traj.npz"
    r = run_cli("export", "trajectory", missing, "--out", tmp_path / "o.csv")
    assert r.returncode == 2
    assert "no such trajectory file" in r.stderr
    r = run_cli("export", "trajectory", tmp_path / "t.traj.npz", "--out", tmp_path / "o.txt")
    assert r.returncode == 2
    assert "--format csv|geojson" in r.stderr
