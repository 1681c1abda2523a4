"""Multi-leg missions: a sample return, an asteroid tour, a gravity assist, solved as one NLP.

    from esail.mission import Mission, Stop, solve_mission
    mission = Mission(stops=[Stop("didymos", stay_min_days=30), Stop("earth", event="flyby")],
                      depart="2029-01-01")
    sol = solve_mission(mission)         # the legs flown one after another, then jointly
    sol.total_days, sol.verified, sol.events

:mod:`~esail.mission.model` (the mission and its stops), :mod:`~esail.mission.events` (what
happens at a stop: a stay, a flyby, a gravity assist; each owns its NLP rows),
:mod:`~esail.mission.nlp` (the joint NLP over every leg), :mod:`~esail.mission.solve` (the
chained warm start and the joint solve), :mod:`~esail.mission.verify`,
:mod:`~esail.mission.solution` and :mod:`~esail.mission.file` (mission files,
``mission_from_file("mission.toml").solve()``: docs/missions.md). Units: days, km, km/s at
the boundary; canonical inside.
"""

from __future__ import annotations

from .file import MissionFile, mission_from_file
from .model import Mission, Stop
from .solution import MissionSolution
from .solve import solve_mission

__all__ = ["Mission", "MissionFile", "MissionSolution", "Stop", "mission_from_file", "solve_mission"]
