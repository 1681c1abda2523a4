"""Tour search: good sequences of N catalogue bodies, pruned by a cheap estimate, a beam of
partial tours, and the finalists solved as missions through the survey runner and store.

    from esail.tour import search_tours
    found = search_tours("bundled", start_between=("2029-01-01", "2029-12-31"), visits=3,
                         stay_min_days=30, store="tours.sqlite")
    found.tours[0]["sequence"], found.tours[0]["total_days"], found.tours[0]["verified"]

:mod:`~esail.tour.estimate` (one leg's flight time, no NLP), :mod:`~esail.tour.catalog` (the
bundled catalogue or a user's elements CSV), :mod:`~esail.tour.search` (the beam and the
orchestration), :mod:`~esail.tour.refine` (a finalist as a runner case). docs/tour.md.
"""

from __future__ import annotations

from .catalog import TourBody, read_catalog
from .search import TourSearch, search_tours

__all__ = ["TourBody", "TourSearch", "read_catalog", "search_tours"]
