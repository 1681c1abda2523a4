"""Every boundary, problem and method provides the members esail.protocols names."""

import numpy as np

import esail
from esail.boundaries import CircularOrbit, FixedStateSource, Flyby, OrbitOf, Rendezvous as RendezvousEnd
from esail.methods import continuation
from esail.problem import PointToPoint, Rendezvous
from esail.protocols import Boundary, Method, Problem, WarmStartable


def test_boundaries_problems_and_methods_meet_their_protocols():
    mars = Rendezvous("mars", "2029-02-01", vinf_depart_km_s=1.0, arrive="orbit", r_min_au=0.9)
    p2p = PointToPoint([1.0, 0, 0], [0, 1.0, 0], [0, 1.5, 0], [-1.5 ** -0.5, 0, 0])
    stage = continuation.circle_stage(mars, 2.0, [0, 0, 1.0], 0.0, 1.0)
    for problem in (mars, p2p, stage, Rendezvous("didymos", "2031-01-01", arrive="flyby")):
        assert isinstance(problem, Problem), problem
        assert isinstance(problem.departure_boundary, Boundary)
        assert isinstance(problem.arrival_boundary, Boundary)
    circle = CircularOrbit(2.0, [0, 0, 1.0], 0.0, 0.0)
    for end in (RendezvousEnd(circle), Flyby(circle), OrbitOf(circle, 1.0),
                RendezvousEnd(FixedStateSource(np.ones(3), np.zeros(3)))):
        assert isinstance(end, Boundary)
    for method in (esail.Direct(), esail.Bezier(), esail.Hybrid()):
        assert isinstance(method, Method)
    assert isinstance(esail.Direct(), WarmStartable) and isinstance(esail.Hybrid(), WarmStartable)
    assert not isinstance(esail.Bezier(), WarmStartable)
    assert not isinstance(object(), Problem) and not isinstance(object(), Boundary)
