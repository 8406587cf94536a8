"""Issue 18 item 1: the free heading goes where the estimated holding power is least.

The power table is the controller's own prediction model trimmed at rest (weather.py,
HoldingPower); a coarse 45 deg table keeps the trims few (10 per table)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cyclo_ocp.nmpc.reference import HoldPoint
from cyclo_ocp.nmpc.weather import (HoldingPower, PowerTable, WeatherSettings, WeatherVaneReference, inside,
                                    turn_toward)

DEG = math.pi / 180.0
SPEED = 0.3          # m/s, the apparent current of every case here


@pytest.fixture(scope="module")
def table():
    from cyclo_ocp.nmpc.prediction import PredictionSettings, build_prediction
    from cyclo_ocp.vehicle.model import model_for
    from cyclo_ocp.vehicle.config import load_vehicle_config

    pm = build_prediction(model_for(load_vehicle_config("explorer_cp")), 0.25, PredictionSettings(jit=False))
    model = HoldingPower(pm, WeatherSettings(step_rad=45 * DEG))
    tab = PowerTable(model, SPEED)
    while not tab.complete:
        tab.advance()
    return tab


def _current_from(deg: float) -> np.ndarray:
    """An apparent current of SPEED coming from ``deg`` (NED)."""
    return -SPEED * np.array([math.cos(deg * DEG), math.sin(deg * DEG), 0.0])


def _reference(table, sector=None, psi0=0.0):
    hold = np.zeros(12)
    hold[2], hold[5] = 10.0, psi0
    s = WeatherSettings(sector_rad=sector, step_rad=45 * DEG)
    ref = WeatherVaneReference(HoldPoint(hold), s, 0.25, table.model)
    ref.table = table              # the load speed does not move: the table is not rebuilt
    return ref


def test_the_trim_balances_a_load_on_the_bow_or_stern_and_not_on_the_beam(table):
    by_deg = {round(math.degrees(b)): i for i, b in enumerate(table.betas)}
    for deg in (0, 180):
        assert table.unbalanced[by_deg[deg]] < 0.05          # N: the CPs and screw meet it
        assert 0.0 <= table.power[by_deg[deg]] < 20.0        # W: a 0.3 m/s current along the axis
    for deg in (90, 270):
        assert table.unbalanced[by_deg[deg]] > 20.0          # the CPs push in the body x-z plane only
    assert table.cost[by_deg[90]] > 1e3 * max(table.cost[by_deg[0]], table.cost[by_deg[180]])
    # the interpolated cost is made from the interpolated load, not interpolated itself
    assert table.at(math.pi / 8) < 0.5 * (table.cost[0] + table.cost[1])


def test_a_load_from_astern_is_held_stern_to_without_the_half_turn(table):
    """The former rule (face the load) turned 180 deg; stern-to costs the model no more."""
    hold = np.zeros(12)
    ref = WeatherVaneReference(HoldPoint(hold), WeatherSettings(step_rad=45 * DEG), 0.25, table.model)
    seen = [ref.observe(_current_from(180.0)) for _ in range(120)]     # 30 s; builds its own table
    assert ref.tables_built == 1 and ref.table.speed == pytest.approx(SPEED)
    assert np.max(np.abs(seen)) < 1e-9
    est = ref.summary()["heading_estimate"]
    assert est["chosen"]["unbalanced_N"] < 0.05 and est["chosen"]["heading_deg"] == pytest.approx(0.0, abs=1e-6)
    # from 135 deg: stern-to at -45 is a 45 deg turn, bow-in at 135 a 135 deg turn
    quarter = _reference(table)
    for _ in range(80):
        quarter.observe(_current_from(135.0))
    assert math.degrees(quarter.psi) == pytest.approx(-45.0, abs=1e-6)
    # from 045 the bow turns in (45 deg, against 135 to go stern-to)
    bow = _reference(table)
    for _ in range(80):
        bow.observe(_current_from(45.0))
    assert math.degrees(bow.psi) == pytest.approx(45.0, abs=1e-6)
    est = bow.summary()["heading_estimate"]
    assert est["chosen"]["cost_W"] < 1e-3 * est["held"]["cost_W"]


def test_a_sector_gives_its_cheaper_end_reached_inside_it(table):
    """Load from 090, sector [-30, 30]: 30 is 60 deg off the load, -30 is 120 deg off, and
    the trim needs less there (the rudder, aft, meets a load from abaft the beam)."""
    cost_60, cost_120 = table.at(60 * DEG), table.at(120 * DEG)
    assert cost_120 < cost_60
    ref = _reference(table, sector=(-30 * DEG, 30 * DEG))
    seen = [ref.observe(_current_from(90.0)) for _ in range(60)]
    assert math.degrees(seen[-1]) == pytest.approx(-30.0, abs=1e-6)
    assert all(inside(p, ref.s.sector_rad) for p in seen)


def test_a_turn_inside_a_sector_goes_along_it_not_the_short_way_out():
    sector = (0.0, 270 * DEG)                # clockwise from 000 to 270: 270-360 forbidden
    psi = 10 * DEG
    for _ in range(40):
        psi = turn_toward(psi, 260 * DEG, 10 * DEG, sector)
        assert inside(psi, sector)
    assert math.degrees(psi) % 360 == pytest.approx(260.0)
    # no sector: the shorter way (through north)
    assert math.degrees(turn_toward(10 * DEG, 260 * DEG, 10 * DEG, None)) == pytest.approx(0.0)


def test_only_minima_compete_a_cheap_flank_is_not_taken_for_a_shorter_turn():
    """The measured 0.2 m/s case (load from 130): 15 deg off the stern costs the trim 5.4 W
    against 0.4 W, inside the 20 % + 5 W tolerance, and was taken for its shorter turn."""
    from types import SimpleNamespace

    tab = PowerTable.__new__(PowerTable)
    tab.model, tab.speed = SimpleNamespace(s=WeatherSettings()), SPEED
    tab.betas = np.arange(24) * 15 * DEG
    tab.power = np.full(24, 50.0)
    tab.power[[0, 12]] = 0.4, 0.5                 # bow and stern into the load
    tab.power[[1, 23, 11, 13]] = 5.0              # their flanks
    tab.unbalanced = np.zeros(24)
    hold = np.zeros(12)
    ref = WeatherVaneReference(HoldPoint(hold), WeatherSettings(), 0.25, tab.model)
    ref.table = tab
    ref._seen_s = 1e9
    load = _current_from(130.0)
    for _ in range(60):
        ref.observe(load)
    assert math.degrees(ref.goal) == pytest.approx(130.0 - 180.0)
