"""Terrain following (issue 44): the seabed as data, the DVL's four beams over it, the altitude mode.

The seabed is held to what it was made of (a grade, a ridge's height, a roughness's RMS, a seed's
repeat) and to a user's grid read back from GeoTIFF and NetCDF files written here; the beams to the
analytical ranges over a plane; the altitude mode to a ramp, its guard and its hold; the closed
loop to what it is for: the survey kept above the seabed, closer with the slope as feed-forward.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from infante_control.guidance.altitude import AltitudeConfigError, AltitudeHold, AltitudeSettings
from infante_missions.scenario import ScenarioError, load_scenario, scenario_from_document, stack_parameters
from infante_sim.dvl_beams import altitude_and_lock, beam_directions_ned, beam_ranges
from infante_sim.seabed import Seabed, SeabedError, read_bathymetry, synthetic_seabed


def test_a_synthetic_seabed_is_what_it_was_made_of():
    sloped = synthetic_seabed(70.0, slope_pct=-15.0, slope_from_m=150.0, slope_to_m=350.0)
    assert sloped.depth_at(100.0, 0.0) == pytest.approx(70.0)
    assert sloped.depth_at(400.0, 0.0) == pytest.approx(70.0 - 0.15 * 200.0)
    assert sloped.slope_at(250.0, 0.0)[0] == pytest.approx(-0.15, abs=1e-9)
    ridge = synthetic_seabed(70.0, ridges=({"height_m": 10.0, "width_m": 30.0, "north_m": 700.0},))
    assert ridge.depth_at(700.0, 0.0) == pytest.approx(60.0)
    assert ridge.depth_at(730.0, 0.0) == pytest.approx(70.0 - 10.0 * math.exp(-0.5))
    rough = synthetic_seabed(70.0, roughness_rms_m=0.4, seed=3)
    assert float(np.std(rough.depth_m)) == pytest.approx(0.4, rel=1e-6)
    assert np.array_equal(rough.depth_m, synthetic_seabed(70.0, roughness_rms_m=0.4, seed=3).depth_m)
    assert not np.array_equal(rough.depth_m, synthetic_seabed(70.0, roughness_rms_m=0.4, seed=4).depth_m)
    assert sloped.depth_at(-1e4, 0.0) == pytest.approx(70.0)  # beyond the grid: its edge


@pytest.mark.parametrize("kwargs, message", [
    ({"mean_depth_m": -5.0}, "mean_depth_m must be a finite number > 0"),
    ({"ridges": ({"height_m": 80.0, "width_m": 30.0, "north_m": 0.0},)}, "reaches the surface"),
    ({"ridges": ({"heigth_m": 8.0},)}, r"ridges\[0\] must be a mapping of"),
    ({"slope_pct": -5.0, "slope_from_m": 300.0, "slope_to_m": 100.0}, "slope_from_m 300.0 must be before"),
    ({"cell_m": 0.0}, "cell_m must be"),
])
def test_a_seabed_that_cannot_be_made_is_named(kwargs, message):
    with pytest.raises(SeabedError, match=message):
        synthetic_seabed(**dict({"mean_depth_m": 60.0}, **kwargs))


def _write(path, depth, crs, transform, driver="GTiff", nodata=None):
    """A single-band grid at ``path``; NetCDF through GDAL's copy of a GeoTIFF (CF lat/lon, as GEBCO's are)."""
    import rasterio
    import rasterio.shutil

    tif = path.with_suffix(".tif") if driver != "GTiff" else path
    with rasterio.open(tif, "w", driver="GTiff", height=depth.shape[0], width=depth.shape[1], count=1,
                       dtype="float64", crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(depth, 1)
    if driver != "GTiff":
        rasterio.shutil.copy(tif, path, driver=driver)
        tif.unlink()


def test_a_users_grid_is_read_back_from_geotiff_and_netcdf_in_the_local_frame(tmp_path):
    from infante_core.frames import ned_from_geodetic
    from rasterio.transform import from_origin

    rows, cols = 40, 30
    north = np.arange(rows)[::-1] * 10.0  # the raster's top row is its north
    east = np.arange(cols) * 10.0
    elevation = -(50.0 + 0.1 * north[:, None] + 0.05 * east[None, :])  # deepening north and east
    utm = tmp_path / "utm.tif"
    _write(utm, elevation, "EPSG:32629", from_origin(500000.0, 4300000.0, 10.0, 10.0))
    seabed = read_bathymetry(utm)
    # the grid's centre is the origin: depth there is the cells' mean plane value
    assert seabed.depth_at(0.0, 0.0) == pytest.approx(50.0 + 0.1 * 195.0 + 0.05 * 145.0, abs=1e-6)
    assert seabed.slope_at(0.0, 0.0) == pytest.approx((0.1, 0.05), abs=1e-9)
    lat0, lon0, step = 38.7, -9.4, 1e-4  # a geographic grid, in degrees, about a datum
    geo = tmp_path / "geo.nc"
    _write(geo, elevation, "EPSG:4326", from_origin(lon0 - step / 2, lat0 + (rows - 0.5) * step, step, step),
           driver="netCDF")
    seabed = read_bathymetry(geo, origin_lat_lon=(lat0, lon0))
    n, e = ned_from_geodetic(lat0 + 10 * step, lon0 + 5 * step, lat0, lon0)  # cell (row 10 from the south, col 5)
    assert seabed.depth_at(n, e) == pytest.approx(50.0 + 0.1 * 100.0 + 0.05 * 50.0, abs=1e-6)


def test_a_grid_that_cannot_be_used_is_named(tmp_path):
    from rasterio.transform import from_origin

    junk = tmp_path / "junk.tif"
    junk.write_text("not a raster")
    with pytest.raises(SeabedError, match="junk.tif: not a raster rasterio reads"):
        read_bathymetry(junk)
    holes = np.full((5, 5), -40.0)
    holes[2, 2] = -9999.0
    gappy = tmp_path / "gappy.tif"
    _write(gappy, holes, "EPSG:32629", from_origin(0.0, 50.0, 10.0, 10.0), nodata=-9999.0)
    with pytest.raises(SeabedError, match="1 nodata cell"):
        read_bathymetry(gappy)
    land = tmp_path / "land.tif"
    _write(land, np.full((5, 5), 3.0), "EPSG:32629", from_origin(0.0, 50.0, 10.0, 10.0))
    with pytest.raises(SeabedError, match="below the surface"):
        read_bathymetry(land)


def test_the_beams_ranges_over_a_plane_are_the_analytical_ones_and_lock_needs_three():
    grade = 0.15  # deepening northwards
    plane = synthetic_seabed(60.0, slope_pct=15.0, north_m=(-200.0, 200.0), east_m=(-200.0, 200.0), cell_m=5.0)
    for euler in ((0.0, 0.0, 0.0), (0.05, 0.2, 0.3), (0.0, -0.3, 1.0)):
        d = beam_directions_ned(euler)
        expected = (60.0 - 40.0) / (d[:, 2] - grade * d[:, 0])
        assert beam_ranges(plane, (0.0, 0.0, 40.0), euler, 500.0) == pytest.approx(expected, rel=1e-5)
    flat = synthetic_seabed(60.0)
    altitude, lock, _ = altitude_and_lock(flat, (0.0, 0.0, 40.0), (0.1, 0.2, 0.0), 90.0)
    assert lock and altitude == pytest.approx(20.0, rel=1e-9)
    assert altitude_and_lock(flat, (0.0, 0.0, 40.0), (0.0, 0.0, 0.0), 19.0)[1] is False  # 20 m above, 19 m the limit
    _, lock, ranges = altitude_and_lock(flat, (0.0, 0.0, 40.0), (0.0, 1.2, 0.0), 90.0)  # pitched up 69 deg
    assert np.isnan(ranges[0]) and lock  # the forward beam looks above the horizon: three beams left


def test_the_altitude_mode_follows_a_ramp_leads_it_and_guards_the_minimum():
    settings = AltitudeSettings(altitude_m=10.0, min_altitude_m=4.0, seabed_time_constant_s=3.0, lead_s=2.0)
    hold = AltitudeHold(settings)
    depth = 50.0
    for i in range(600):  # the seabed rising at 0.3 m/s (15 % at 2 m/s) under a vehicle at a fixed depth
        t = 0.1 * i
        seabed = 80.0 - 0.3 * t
        setpoint = hold.update(t, depth, seabed - depth)
    assert hold.seabed_rate_mps == pytest.approx(-0.3, rel=1e-3)
    assert setpoint == pytest.approx(seabed - 0.3 * 2.0 - 10.0, abs=1e-3)  # the lead: the slope times lead_s
    plain = AltitudeHold(dataclasses.replace(settings, slope_feedforward=False))
    for i in range(600):
        t = 0.1 * i
        plain_setpoint = plain.update(t, depth, 80.0 - 0.3 * t - depth)
    assert plain_setpoint == pytest.approx(80.0 - 0.3 * 59.9 - 10.0, abs=1e-3)
    assert hold.update(60.0, 20.0, 2.0) <= 20.0 - 2.0  # 2 m above the seabed: up by the shortfall at once
    held = hold.seabed_m
    assert hold.update(70.0, 30.0, None) < 70.0 and hold.seabed_m != held  # no lock: the estimate coasts
    with pytest.raises(AltitudeConfigError, match="min_altitude_m 12 m is above its altitude_m 10 m"):
        AltitudeSettings(altitude_m=10.0, min_altitude_m=12.0)


def _doc(**terrain):
    import yaml

    from infante_missions.scenario import config_dir

    document = yaml.safe_load((config_dir("scenarios") / "terrain_survey.yaml").read_text())
    document["terrain"].update(terrain)
    return document


@pytest.mark.parametrize("change, message", [
    ({"altitude_m": -1.0}, r"terrain: altitude mode altitude_m must be a number in \[0.5, 200\], got -1.0"),
    ({"seabed": {"mean_depth_m": 70.0, "slopes": 3}}, r"unknown field\(s\) \['terrain\.seabed\.slopes'\]"),
    ({"seabed": {"file": "/nonexistent/bathymetry.tif"}},
     r"terrain\.seabed: /nonexistent/bathymetry\.tif: not a raster"),
    ({"seabed": {"mean_depth_m": 70.0, "ridges": [{"height_m": 90.0, "width_m": 10.0, "north_m": 5.0}]}},
     "reaches the surface"),
])
def test_a_terrain_section_that_cannot_be_flown_is_named(change, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_document(_doc(**change), "t.yaml")


def test_terrain_needs_the_estimate_and_the_ros_stack_refuses_it_by_name():
    document = _doc()
    document["navigation"] = "truth"
    with pytest.raises(ScenarioError, match="terrain needs navigation: estimated"):
        scenario_from_document(document, "t.yaml")
    with pytest.raises(ScenarioError, match=r"terrain are flown on the pure core only"):
        stack_parameters(load_scenario("terrain_survey"), "gs", None)


def test_the_survey_keeps_its_altitude_over_the_slope_closer_with_the_feedforward():
    from infante_missions.campaign import run_scenario_core

    scenario = load_scenario("terrain_survey")
    short = dataclasses.replace(scenario, duration_s=200.0)  # over the slope (75 s to 175 s at 2 m/s)
    metrics = {ff: run_scenario_core(dataclasses.replace(short, terrain=dict(short.terrain, slope_feedforward=ff)),
                                     "gs")["metrics"] for ff in (True, False)}
    for m in metrics.values():
        assert not m.get("lost") and m["bottom_lock_fraction"] > 0.99  # all but the first instant, before a ping
        assert m["altitude_min_m"] > 8.0  # 10 m asked, the seabed rising 30 m
    assert metrics[True]["altitude_error_rms_m"] < 0.8 * metrics[False]["altitude_error_rms_m"]


def test_a_run_whose_hull_meets_the_seabed_is_lost():
    from infante_missions.campaign import run_scenario_core

    scenario = load_scenario("terrain_survey")
    # 3 m above a flat seabed, then a 10 m wall (a ridge 2 m across) the beams see too late to climb
    wall = {"mean_depth_m": 70.0, "ridges": [{"height_m": 10.0, "width_m": 2.0, "north_m": 40.0}]}
    low = dataclasses.replace(scenario, duration_s=40.0, initial=dict(scenario.initial, depth_m=67.0),
                              terrain=dict(scenario.terrain, seabed=wall, altitude_m=3.0, min_altitude_m=2.0))
    out = run_scenario_core(low, "gs")
    assert out["metrics"]["lost"].startswith("hit the seabed: altitude")
    seabed = Seabed(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.full((2, 2), 10.0))
    assert seabed.depth_at(0.5, 0.5) == pytest.approx(10.0)


def test_a_terrain_campaign_draws_a_seabed_per_run_and_flies_it():
    import yaml

    from infante_missions.campaign import (
        CampaignError,
        campaign_from_document,
        dispersed_scenario,
        draw_run,
        run_one,
    )
    from infante_missions.scenario import config_dir, terrain_seabed

    doc = yaml.safe_load((config_dir("campaigns") / "terrain.yaml").read_text())
    campaign = campaign_from_document(doc, "terrain.yaml")
    draws = [draw_run(campaign, i) for i in range(20)]
    for d in draws:
        assert -15.0 <= d.seabed["slope_pct"] <= 15.0 and 3.0 <= d.seabed["ridge_height_m"] <= 12.0
    assert len({d.seabed["seed"] for d in draws}) == 20
    scenario = dispersed_scenario(campaign.scenario("terrain_survey"), campaign, draws[5])
    fields = scenario.terrain["seabed"]
    assert fields["slope_pct"] == draws[5].seabed["slope_pct"]
    assert fields["slope_to_m"] - fields["slope_from_m"] == pytest.approx(draws[5].seabed["slope_length_m"])
    seabed = terrain_seabed(scenario.terrain)
    ridge = fields["ridges"][0]
    start_depth = seabed.depth_at(0.0, 0.0)
    assert seabed.depth_at(ridge["north_m"], 0.0) == pytest.approx(
        start_depth + fields["slope_pct"] / 100.0 * (fields["slope_to_m"] - fields["slope_from_m"])
        - ridge["height_m"], abs=2.5)  # the roughness's few tenths on top
    row = run_one(dataclasses.replace(campaign, scenarios=(dataclasses.replace(
        campaign.scenario("terrain_survey"), duration_s=40.0),)), "terrain_survey", "gs", 5)
    assert row["seabed_slope_pct"] == draws[5].seabed["slope_pct"] and math.isfinite(row["altitude_min_m"])
    doc["scenarios"] = ["nav_waves"]
    with pytest.raises(CampaignError, match="scenario 'nav_waves' has no synthetic seabed to disperse"):
        campaign_from_document(doc, "terrain.yaml")
