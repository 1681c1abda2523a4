"""The direct method: convergence, verification, and independence of the discretisation."""

import math

import numpy as np
import pytest

import esail
from esail.ephemeris.kepler import OrbitalElements, elements_to_state
from esail.problem import PointToPoint, Rendezvous
from esail.sail import ESail
from esail.units import TU_DAYS
from esail.verify import propagate_segments


@pytest.fixture(scope="module")
def earth_mars():
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    return esail.solve(problem, esail.Direct())


def test_earth_mars_converges_and_verifies(earth_mars):
    sol = earth_mars
    assert sol.converged, sol.solver_status
    v = sol.verification
    assert v["position_miss_km"] <= 100.0
    assert v["velocity_miss_m_s"] <= 0.01
    assert v["max_control_violation"] <= 1e-6
    assert sol.verified
    # The study's Earth -> Mars optimum was 476 d for an unstated launch date; ours for
    # 2029-02-01 must be of that order (a few hundred days), not a multi-revolution artefact.
    assert 350.0 < sol.tf_days < 700.0


def test_solution_json_round_trip(earth_mars, tmp_path):
    paths = earth_mars.write(tmp_path)
    back = esail.Solution.from_json(paths["solution"])
    assert back.tf_days == pytest.approx(earth_mars.tf_days, abs=1e-9)
    np.testing.assert_allclose(back.x_nodes, earth_mars.x_nodes)
    assert back.problem.to_dict() == earth_mars.problem.to_dict()
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0]
    assert header.startswith("t_days,x_km,y_km,z_km,vx_km_s")
    # Re-verifying the re-read solution gives the same figures.
    again = back.verify()
    assert again["position_miss_km"] == pytest.approx(earth_mars.verification["position_miss_km"], abs=0.01)


def test_coarse_and_fine_meshes_agree(earth_mars):
    revs = earth_mars.info["revs"]
    coarse = esail.solve(earth_mars.problem, esail.Direct(segments=24, revs=revs))
    fine = esail.solve(earth_mars.problem, esail.Direct(segments=60, revs=revs))
    assert coarse.converged and fine.converged
    assert coarse.tf_days == pytest.approx(fine.tf_days, rel=5e-3)


def _coast_problem(tf_days=None):
    el = dict(a_au=1.3, e=0.2, i_deg=5.0, raan_deg=20.0, argp_deg=60.0, M_deg=10.0)
    r0, v0 = elements_to_state(OrbitalElements(**el))
    T = 250.0 / TU_DAYS
    n = el["a_au"] ** -1.5
    rf, vf = elements_to_state(OrbitalElements(**{**el, "M_deg": el["M_deg"] + math.degrees(n * T)}))
    return PointToPoint(r0=r0, v0=v0, rf=rf, vf=vf, sail=ESail(1.0), tf_days=tf_days), T


def test_pure_coast_with_its_own_flight_time_is_feasible_and_verifies():
    problem, T = _coast_problem(tf_days=250.0)
    sol = esail.solve(problem, esail.Direct(segments=30))
    assert sol.converged, sol.solver_status
    assert sol.tf == pytest.approx(T, rel=1e-12)
    assert sol.verified, sol.verification


def test_free_flight_time_beats_the_coast():
    """No longer than the coast that is feasible for it, up to the lifted control cone's throttle
    floor (kappa >= 1e-5 where the flight time is free: measured 4.3e-6 longer here)."""
    problem, T = _coast_problem()
    sol = esail.solve(problem, esail.Direct(segments=30))
    assert sol.converged and sol.verified
    assert sol.tf <= T * (1 + 1e-5)


def test_sail_off_conserves_energy_and_angular_momentum():
    sail = ESail(1.0)
    r0, v0 = elements_to_state(OrbitalElements(a_au=2.0, e=0.6, i_deg=17.0, raan_deg=5.0, argp_deg=10.0, M_deg=0.0))
    t = np.linspace(0.0, 60.0, 13)  # about 8 orbits
    n = len(t) - 1
    out = propagate_segments(sail, np.concatenate([r0, v0]), t, np.zeros(n), np.zeros(n), np.zeros(n))
    from esail.dynamics import angular_momentum, energy

    e0, h0 = energy(r0, v0), angular_momentum(r0, v0)
    for x in out:
        assert energy(x[:3], x[3:]) == pytest.approx(e0, rel=1e-10)
        np.testing.assert_allclose(angular_momentum(x[:3], x[3:]), h0, rtol=0, atol=1e-10)


def test_bad_method_settings_are_named():
    with pytest.raises(esail.InputError, match="segments"):
        esail.Direct(segments=2)
    with pytest.raises(esail.InputError, match="revs"):
        esail.Direct(revs=-1)


def test_bad_problems_are_named():
    with pytest.raises(esail.InputError, match="both"):
        Rendezvous("earth", depart="2029-02-01")
    with pytest.raises(esail.InputError, match="max_days"):
        Rendezvous("mars", depart="2029-02-01", max_days=-5)
    with pytest.raises(esail.InputError, match="ephemeris"):
        Rendezvous("mars", depart="2050-01-01", max_days=3000)
    with pytest.raises(esail.EphemerisRangeError, match="1899"):
        Rendezvous("mars", depart="2060-01-01")


def test_free_departure_epoch_improves_on_the_fixed_date(earth_mars):
    """With the departure epoch free in [D - 10 d, D + 40 d] the optimum is no longer than at D.

    Measured: the Earth->Mars optimum moves to 2029-03-09 (475.7 d against 503.9 d on 2029-02-01).
    """
    window = ("2029-01-22", "2029-03-13")
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0), depart_between=window)
    sol = esail.Direct(candidates=1).solve(problem)
    assert sol.verified, sol.verdict()
    assert sol.tf_days <= earth_mars.tf_days + 1e-3
    lo, hi = (esail.parse_epoch(e) for e in window)
    assert lo - 1.0 <= sol.departure_et <= hi + 1.0
    assert sol.departure_et == pytest.approx(sol.info["departure_et"], abs=1e-6)
    # The solution's problem is fixed at the optimised epoch and keeps the interval on record.
    back = esail.Solution.from_json(sol.to_json())
    assert back.departure_et == pytest.approx(sol.departure_et, abs=1e-3)
    assert back.problem.depart_window == pytest.approx((lo, hi), abs=1e-3)


def test_a_too_coarse_mesh_is_refined_until_it_verifies():
    """A converged solve on a mesh too coarse for the transcription error is refined, warm-started."""
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    # 10 segments converge and miss by thousands of km (8117 km measured); 8 converged on one
    # machine and ran into the iteration limit on another (an AMD EPYC, OpenBLAS's kernels).
    coarse = esail.Direct(segments=10, revs=0).solve(problem)
    assert coarse.converged and not coarse.verified
    refined = esail.Direct(revs=0).refine(problem, coarse)
    assert refined.verified, refined.verification
    assert len(refined.kappa) > 10
    assert refined.info["mesh_refinements"][0]["segments"] == 10


# The study's long reference transfers (MODEL.md section 8): each must converge and verify.
# Measured flight times are in docs/direct.md; the bounds here only reject a wrong family.
@pytest.mark.slow
@pytest.mark.parametrize("target, depart, lo_days, hi_days", [
    ("didymos", "2031-01-01", 700.0, 1100.0),
    ("dionysus", "2030-01-01", 900.0, 1500.0),
    ("jupiter", "2031-01-01", 2500.0, 4500.0),
])
def test_reference_transfer_converges_and_verifies(target, depart, lo_days, hi_days):
    sol = esail.solve(Rendezvous(target, depart=depart, sail=ESail(1.0)))
    assert sol.verified, (sol.verdict(), sol.info.get("candidates"))
    assert lo_days < sol.tf_days < hi_days


def test_continuation_restarts_from_the_exact_point_and_reuses_the_solver(earth_mars):
    """A neighbouring date restarts IPOPT from the earlier solution's own point and multipliers,
    read back from JSON, on the same IPOPT instance (the epoch is an NLP parameter)."""
    from esail.methods import direct as direct_module

    back = esail.Solution.from_json(earth_mars.to_json())
    point = back.nlp_point
    assert point["segments"] == len(earth_mars.kappa) and point["degree"] == 3
    np.testing.assert_array_equal(point["x"], earth_mars.nlp_point["x"])  # exact round trip
    np.testing.assert_array_equal(point["lam_g"], earth_mars.nlp_point["lam_g"])
    method = esail.Direct()
    later = Rendezvous("mars", depart=earth_mars.departure_et + 5 * 86400.0, sail=ESail(1.0))
    first = method.solve_from_solution(later, back)
    assert first.info["warm_start"] == "solution (exact point)"
    assert first.verified, first.verification
    # Five days later the optimum is about five days shorter (the arrival barely moves), and a
    # cold solve from the automatic guesses finds the same flight time.
    cold = esail.Direct(candidates=1).solve(later)
    assert first.tf_days == pytest.approx(cold.tf_days, rel=2e-3)
    assert first.iterations < cold.iterations
    built = {key: id(solver) for key, solver in direct_module._SOLVERS.items()}
    again = method.solve_from_solution(
        Rendezvous("mars", depart=earth_mars.departure_et + 10 * 86400.0, sail=ESail(1.0)), first)
    assert again.verified
    # no new IPOPT instance: the same keys, the same objects
    assert {key: id(solver) for key, solver in direct_module._SOLVERS.items()} == built


def test_a_stalled_restart_is_retried_with_another_barrier_and_counts_every_iteration(earth_mars):
    """With ``stall_iter`` an attempt that has not converged by then is retried from the same
    start with the next barrier setting; the answer is the same optimum, its iteration count is
    the total, and info["restarts"] lists the attempts. Three iterations cannot restart a
    date 20 days later, so every attempt stalls."""
    from esail.methods.direct import RETRY_BARRIERS

    later = Rendezvous("mars", depart=earth_mars.departure_et + 20 * 86400.0, sail=ESail(1.0))
    method = esail.Direct()
    plain = method.solve_from_solution(later, earth_mars)
    assert plain.converged and "restarts" not in plain.info
    laddered = method.solve_from_solution(later, earth_mars, stall_iter=3)
    tried = laddered.info["restarts"]
    # every setting once, the direct method's own (adaptive, loqo) first and not again
    assert tried == [{"barrier": b, "iterations": 3, "converged": False}
                     for b in ["own", *RETRY_BARRIERS[1:]]]
    assert laddered.iterations == 9 and not laddered.converged
    # given room, the first attempt converges and nothing is retried
    roomy = method.solve_from_solution(later, earth_mars, stall_iter=plain.iterations)
    assert roomy.converged and "restarts" not in roomy.info
    assert roomy.tf_days == pytest.approx(plain.tf_days, rel=1e-12)
    # the budget bounds the attempts together
    capped = method.solve_from_solution(later, earth_mars, max_iter=7, stall_iter=3)
    assert capped.iterations <= 7 and not capped.converged


def test_a_stalled_cold_start_is_retried_with_every_other_barrier_once():
    """solve_shape_retrying (the continuation's first circle): from a cubic guess, attempts of
    ``stall_iter`` iterations, the default barrier (adaptive, loqo) first and not repeated, then
    each other barrier of RETRY_BARRIERS from the same guess; given room, one attempt."""
    from esail.methods import guess
    from esail.methods.direct import RETRY_BARRIERS

    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    cand = guess.candidates(problem, problem.sail.ac)[0]
    r0, v0 = problem.departure_state()
    shape = guess.cubic_shape(r0, v0, *problem.arrival_state(cand.T), cand.T, cand.sweep)
    method = esail.Direct()
    stalled = method.solve_shape_retrying(problem, shape, cand.sweep, stall_iter=3, verify=False)
    assert stalled.info["restarts"] == [{"barrier": b, "iterations": 3, "converged": False}
                                        for b in ["default", *RETRY_BARRIERS[1:]]]
    assert stalled.iterations == 9 and not stalled.converged
    roomy = method.solve_shape_retrying(problem, shape, cand.sweep, stall_iter=1000)
    plain = method.solve_shape(problem, shape, cand.sweep)
    assert roomy.converged and "restarts" not in roomy.info
    assert roomy.iterations == plain.iterations
    assert roomy.tf_days == pytest.approx(plain.tf_days, rel=1e-12)


def test_mapped_graph_gives_the_same_solve_as_the_inlined_one(earth_mars):
    """graph="mx" (one segment function mapped over the mesh) is the same NLP as "sx"."""
    problem = earth_mars.problem
    revs = earth_mars.info["revs"]
    sx = esail.Direct(segments=30, revs=revs).solve(problem)
    mx = esail.Direct(segments=30, revs=revs, graph="mx").solve(problem)
    assert sx.converged and mx.converged and mx.verified
    assert mx.iterations == sx.iterations
    assert mx.tf_days == pytest.approx(sx.tf_days, rel=1e-9)
    with pytest.raises(esail.InputError, match="graph"):
        esail.Direct(graph="dense")


@pytest.mark.parametrize("target, depart", [("mars", "2029-02-01"), ("venus", "2028-06-01")])
def test_refinement_from_a_coarse_optimum_that_misses_converges(target, depart):
    """A converged optimum on too coarse a mesh (10 segments) misses the target; its re-solve on
    a finer mesh (REFINE_IPOPT, from the coarse optimum interpolated) verifies and stays on the
    coarse optimum's family. Measured 2026-12-22: Mars 504.13 -> 503.89 d, Venus 454.92 ->
    454.09 d, each refined once.

    It used to start from the first candidate's own mesh on Earth -> Venus 2029-04-01 (435.28 d
    on 30 segments, 143 km miss, whose re-solve on 52 segments once left for an infeasible 303 d
    point); which optimum, if any, that cold start reaches turned out to depend on the last bits
    of the derivatives (OpenBLAS's kernels by CPU; the assembled Jacobian and Hessian of
    transcription._assembled_derivatives): 435.28 d, 595.65 d, or no convergence. The coarse
    mesh makes the starting optimum deterministic."""
    from esail.methods import guess

    problem = Rendezvous(target, depart=depart, sail=ESail(1.0))
    coarse_method = esail.Direct(segments=10)
    coarse = next(sol for sol in (coarse_method.solve_from_shape(problem, cand)
                                  for cand in guess.candidates(problem, problem.sail.ac)) if sol.converged)
    assert coarse.converged and not coarse.verified, coarse.verdict()
    fine = esail.Direct().refine(problem, coarse)
    assert fine.verified, fine.info["mesh_refinements"]
    assert len(fine.kappa) > 10 and abs(fine.tf_days - coarse.tf_days) < 0.01 * coarse.tf_days


@pytest.mark.slow
def test_a_stalled_refinement_is_retried_with_another_barrier():
    # Point to point 1 -> 0.5 AU at 1 mm/s^2 as the grid poses it (max_days 3000): the
    # 71-segment optimum (585.43 d) misses by 172 km, and its re-solve on 132 segments under
    # REFINE_IPOPT alone ran 1177 iterations without converging (the case gave up at 120 s).
    phase = math.radians(300.0)
    problem = PointToPoint([1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                           [0.5 * math.cos(phase), 0.5 * math.sin(phase), 0.0],
                           [-(0.5 ** -0.5) * math.sin(phase), 0.5 ** -0.5 * math.cos(phase), 0.0],
                           sail=ESail(1.0), max_days=3000)
    sol = esail.solve(problem, esail.Direct(candidates=1), max_time_s=300)
    assert sol.converged and sol.verified, sol.solver_status
    assert abs(sol.tf_days - 585.42) < 0.1  # days
    assert sol.info["restarts"][0]["converged"] is False  # the first barrier stalled, the retry won


_KINDS = {
    "rendezvous": dict(target="mars", depart="2029-02-01"),
    "always on": dict(target="didymos", depart="2031-01-01", sail=ESail(1.0, throttle="on")),
    "photon": dict(target="venus", depart="2029-04-01", sail=esail.PhotonSail(1.0)),
    "free departure": dict(target="mars", depart="2029-02-20", depart_between=("2029-02-01", "2029-03-20")),
    "vinf departure, flyby with bounds": dict(target="mars", depart="2029-02-01", vinf_depart_km_s=2.0,
                                              arrive="flyby", vinf_arrive_min_km_s=1.0, vinf_arrive_max_km_s=9.0),
    "orbit, r_min": dict(target="jupiter", depart="2031-01-01", arrive="orbit", r_min_au=0.9, r_max_au=6.0),
    "max-vinf": dict(target="venus", depart="2028-06-01", arrive="flyby", objective="max-vinf", max_days=450),
}


@pytest.mark.parametrize("graph", ["sx", "mx"])
@pytest.mark.parametrize("kind", sorted(_KINDS))
def test_assembled_derivatives_equal_casadis_own(kind, graph):
    """The Jacobian and Lagrangian Hessian put together from one segment's derivatives
    (transcription._assembled_derivatives) equal CasADi's own derivatives of the whole NLP,
    at a random point with random multipliers, for every boundary kind, sail and control form."""
    import casadi as ca

    from esail.methods.direct.transcription import _symbolic

    args = dict(_KINDS[kind])
    problem = Rendezvous(sail=args.pop("sail", ESail(1.0)), **args)
    _, *ephemerides = problem.epoch_functions()
    rng = np.random.default_rng(7)
    for lifted in (True, False):
        built = _symbolic(problem, 6, 3, ephemerides, lifted=lifted, graph=graph)
        nlp, mine = built["nlp"], built["derivatives"]()
        x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        lam = type(x).sym("lam", g.numel())
        own_jac = ca.Function("j", [x, p], [ca.jacobian(g, x)])
        own_hess = ca.Function("h", [x, p, lam], [ca.triu(ca.hessian(0.7 * f + ca.dot(lam, g), x)[0])])
        w0 = 0.5 + rng.random(x.numel())
        lam0 = rng.normal(size=g.numel())
        p0 = problem.epoch_tu
        g_mine, J_mine = (np.asarray(ca.DM(v)) for v in mine["jac_g"](w0, p0))
        J_own = np.asarray(ca.DM(own_jac(w0, p0)))
        np.testing.assert_allclose(g_mine.ravel(), np.asarray(ca.Function("g", [x, p], [g])(w0, p0)).ravel())
        np.testing.assert_allclose(J_mine, J_own, rtol=1e-12, atol=1e-12 * np.abs(J_own).max())
        H_mine = np.asarray(ca.DM(mine["hess_lag"](w0, p0, 0.7, lam0)))
        H_own = np.asarray(ca.DM(own_hess(w0, p0, lam0)))
        np.testing.assert_allclose(H_mine, H_own, rtol=1e-12, atol=1e-12 * np.abs(H_own).max())


def test_large_nlps_cap_the_hessian_perturbation(monkeypatch):
    """From LARGE_NLP_VARIABLES variables on, IPOPT's Hessian perturbation stops at
    LARGE_NLP_HESSIAN_PERTURBATION (its restoration phase takes over) instead of climbing to
    1e20 through factorisations that no budget can interrupt; smaller NLPs and a user's own
    setting are left alone."""
    import casadi as ca

    from esail.methods import ipopt
    from esail.methods.direct import solvers
    from esail.methods.direct.transcription import NX

    key = "ipopt.max_hessian_perturbation"
    opts = ipopt.options(max_iter=10, tol=1e-8, constr_tol=1e-8)
    assert ipopt.size_options(ipopt.LARGE_NLP_VARIABLES - 1, opts) == opts
    assert ipopt.size_options(ipopt.LARGE_NLP_VARIABLES, opts)[key] == ipopt.LARGE_NLP_HESSIAN_PERTURBATION
    own = ipopt.options(max_iter=10, tol=1e-8, constr_tol=1e-8, extra={"max_hessian_perturbation": 1e20})
    assert ipopt.size_options(10 ** 6, own)[key] == 1e20

    built = {}
    real = ca.nlpsol

    def spy(name, plugin, nlp, options):
        built[nlp["x"].numel()] = options.get(key)
        return real(name, plugin, nlp, options)

    monkeypatch.setattr(ca, "nlpsol", spy)
    problem = Rendezvous("mars", depart="2029-02-01", sail=ESail(1.0))
    per_segment = NX * 4 + 4  # degree 3: four mesh points of NX states, four controls
    small_seg = 20
    large_seg = ipopt.LARGE_NLP_VARIABLES // per_segment + 1
    for n_seg in (small_seg, large_seg):
        solvers._solver(problem, n_seg, 3, {**opts, "ipopt.max_iter": 11}, True, "mx")
    sizes = sorted(built)
    assert len(sizes) == 2 and sizes[0] < ipopt.LARGE_NLP_VARIABLES <= sizes[1]
    assert built[sizes[0]] is None and built[sizes[1]] == ipopt.LARGE_NLP_HESSIAN_PERTURBATION
