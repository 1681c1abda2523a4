"""Mission files (esail.mission.file): what they read and every refusal, each naming the file,
the stop or table, the key and the value. No solve: every test here is fast."""

import json

import pytest

from esail.epochs import parse_epoch
from esail.errors import InputError
from esail.methods import Direct, Hybrid
from esail.mission import Mission
from esail.mission.file import examples, mission_from_dict, mission_from_file

RETURN = """
name = "Didymos sample return"
start = "earth"
depart = "2029-01-01"
vinf_depart_km_s = 1.5
max_days = 3000
objective = "duration"
[sail]
sail = "esail"
ac_mm_s2 = 0.8
throttle = "on"
alpha_max_deg = 60
[method]
name = "direct"
max_time_s = 120
segments = 40
[[stop]]
body = "didymos"
event = "rendezvous"
stay_min_days = 30
stay_max_days = 200
[[stop]]
body = "earth"
event = "flyby"
vinf_max_km_s = 12
"""

TWO_STOPS = '[[stop]]\nbody = "didymos"\n[[stop]]\nbody = "earth"\nevent = "flyby"\n'


def write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(tmp_path, text, *words, name="m.toml"):
    """The InputError a mission file raises: it names the file and every one of ``words``."""
    path = write(tmp_path, text, name)
    with pytest.raises(InputError) as err:
        mission_from_file(path)
    message = str(err.value)
    assert message.startswith(f"{path}: "), message
    for word in words:
        assert word in message, message
    return message


def test_every_key_is_read_in_its_unit(tmp_path):
    spec = mission_from_file(write(tmp_path, RETURN))
    m = spec.mission
    assert isinstance(m, Mission) and m.name == "Didymos sample return" and m.legs == 2
    assert [b.name for b in m.bodies] == ["Earth", "Didymos", "Earth"]
    assert m.et0 == pytest.approx(parse_epoch("2029-01-01"), abs=1e-6)
    assert m.vinf_depart_km_s == 1.5 and m.max_days == 3000.0 and m.objective == "duration"
    assert (m.sail.kind, m.sail.ac_mm_s2, m.sail.throttle, m.sail.alpha_max_deg) == ("esail", 0.8, "on", 60.0)
    assert (m.stops[0].stay_min_days, m.stops[0].stay_max_days) == (30.0, 200.0)
    assert m.stops[1].event == "flyby" and m.stops[1].vinf_max_km_s == 12
    assert (spec.method_name, spec.method_settings, spec.max_time_s) == ("direct", {"segments": 40}, 120.0)
    method = spec.make_method()
    assert isinstance(method, Direct) and method.segments == 40


def test_defaults_and_a_free_departure_whose_guess_is_the_middle(tmp_path):
    spec = mission_from_file(write(tmp_path, 'depart_between = ["2029-01-01", "2029-01-21"]\n'
                                             'c3_km2_s2 = 4.0\n' + TWO_STOPS))
    m = spec.mission
    lo, hi = parse_epoch("2029-01-01"), parse_epoch("2029-01-21")
    assert m.window_et == pytest.approx((lo, hi)) and m.et0 == pytest.approx(0.5 * (lo + hi), abs=1e-6)
    assert m.vinf_depart_km_s == pytest.approx(2.0)  # sqrt(C3)
    assert m.start == "earth" and m.sail.kind == "esail" and m.sail.ac_mm_s2 == 1.0
    assert spec.method_name is None and spec.max_time_s is None and isinstance(spec.make_method(), Hybrid)


def test_toml_dates_local_are_tdb_and_offset_ones_utc(tmp_path):
    local = mission_from_file(write(tmp_path, "depart = 2029-01-01\n" + TWO_STOPS)).mission
    assert local.et0 == pytest.approx(parse_epoch("2029-01-01"), abs=1e-6)
    utc = mission_from_file(write(tmp_path, "depart = 2029-01-01T00:00:00Z\n" + TWO_STOPS)).mission
    assert utc.et0 == pytest.approx(parse_epoch("2029-01-01T00:00:00 UTC"), abs=1e-3)
    assert 69.0 < utc.et0 - local.et0 < 70.0  # TDB - UTC in 2029: 32.184 s + 37 leap seconds


def test_a_json_file_reads_the_same_and_null_is_absent(tmp_path):
    data = {"depart": "2029-01-01", "max_days": None, "sail": {"ac_mm_s2": 1.2},
            "stop": [{"body": "didymos", "stay_min_days": 10, "kernel": None}, {"body": "earth", "event": "flyby"}]}
    m = mission_from_file(write(tmp_path, json.dumps(data), "m.json")).mission
    assert m.max_days is None and m.sail.ac_mm_s2 == 1.2 and m.stops[0].stay_min_days == 10.0


def test_a_relative_elements_path_is_read_beside_the_mission_file(tmp_path, monkeypatch):
    folder = tmp_path / "mission"
    folder.mkdir()
    (folder / "rock.toml").write_text('name = "Rock"\na_au = 1.3\ne = 0.1\ni_deg = 2.0\nraan_deg = 10.0\n'
                                      'argp_deg = 20.0\nM_deg = 30.0\nepoch = "2029-01-01"\n')
    path = write(folder, 'depart = "2029-01-01"\n[[stop]]\nbody = "Rock"\nelements = "rock.toml"\n')
    monkeypatch.chdir(tmp_path)  # not the file's folder: the path is the file's, not the shell's
    m = mission_from_file(path).mission
    assert m.bodies[1].name == "Rock" and m.stops[0].elements == str(folder / "rock.toml")


@pytest.mark.parametrize("name", ["sample-return-didymos", "tour-3-asteroids", "gravity-assist-mars"])
def test_each_bundled_example_loads_by_name(name):
    assert name in examples()
    spec = mission_from_file(name)
    assert spec.mission.legs >= 2 and spec.path == str(examples()[name])
    spec.make_method()


@pytest.mark.parametrize("text, words", [
    ('depart = "2029-01-01"\nstops = 1\n' + TWO_STOPS, ["unknown key 'stops' (did you mean 'stop'?)", "the keys are name, start"]),
    ('depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\nstay_min = 3\n', ["stop 1 (leg 1's target)", "'stay_min'", "stay_min_days"]),
    ('depart = "2029-01-01"\n[sail]\nac = 1\n' + TWO_STOPS, ["sail: unknown key 'ac'", "ac_mm_s2"]),
    ('depart = "2029-01-01"\n[method]\ndegre = 9\n' + TWO_STOPS, ["method (hybrid): unknown key 'degre' (did you mean 'degree'?)"]),
    ('depart = "2029-01-01"\n[method]\nname = "direct"\ndegree = 9\nsegmets = 3\n' + TWO_STOPS, ["method (direct)", "'segmets'"]),
])
def test_unknown_keys_are_refused_with_the_known_ones(tmp_path, text, words):
    refused(tmp_path, text, *words)


@pytest.mark.parametrize("text, words", [
    ('depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\n[[stop]]\nbody = "earth"\nstay_min_days = "x"\n',
     ["stop 2 (leg 2's target): stay_min_days = 'x': give a number of days"]),
    ('depart = "2029-01-01"\n[[stop]]\nbody = "mars"\nevent = "gravity-assist"\nrp_min_km = "low"\n[[stop]]\nbody = "jupiter"\n',
     ["stop 1 (leg 1's target): rp_min_km = 'low'", "km"]),
    ('depart = "2029-01-01"\n[[stop]]\nbody = 65803\n', ["stop 1 (leg 1's target): body = 65803", "a string"]),
    ('depart = "2029-01-01"\n[[stop]]\nevent = "flyby"\n', ["stop 1 (leg 1's target): body is missing"]),
    ('depart = "2029-01-01"\n', ["no stops", "[[stop]]"]),
    ('depart = "2029-01-01"\nstop = "didymos"\n', ["stop = 'didymos'", "[[stop]] tables"]),
    ('depart = "2029-01-01"\nstop = [1, 2]\n', ["stop 1 (leg 1's target): 1", "table"]),
    (TWO_STOPS, ["depart is missing", "depart_between"]),
    ('depart = 2029\n' + TWO_STOPS, ["depart = 2029", "2029-01-01"]),
    ('depart_between = ["2029-01-01"]\n' + TWO_STOPS, ["depart_between = ['2029-01-01']", "two dates"]),
    ('depart = "2029-01-01"\nmax_days = "long"\n' + TWO_STOPS, ["max_days = 'long'", "number of days"]),
    ('depart = "2029-01-01"\nmax_days = true\n' + TWO_STOPS, ["max_days = True"]),
    ('depart = "2029-01-01"\nname = 3\n' + TWO_STOPS, ["name = 3", "a string"]),
    ('depart = "2029-01-01"\nsail = "esail"\n' + TWO_STOPS, ["sail = 'esail'", "[sail]"]),
    ('depart = "2029-01-01"\n[sail]\nac_mm_s2 = "one"\n' + TWO_STOPS, ["sail: ac_mm_s2 = 'one'", "mm/s^2"]),
    ('depart = "2029-01-01"\n[sail]\nsail = "laser"\n' + TWO_STOPS, ["sail: ", "'laser'", "esail, photon"]),
    ('depart = "2029-01-01"\n[sail]\nac_mm_s2 = -1\n' + TWO_STOPS, ["sail: ", "ac_mm_s2"]),
    ('depart = "2029-01-01"\n[method]\nname = "magic"\n' + TWO_STOPS, ["method: name = 'magic'", "hybrid"]),
    ('depart = "2029-01-01"\n[method]\ndegree = 9.5\n' + TWO_STOPS, ["method: degree = 9.5", "a whole number"]),
    ('depart = "2029-01-01"\n[method]\nmax_time_s = 0\n' + TWO_STOPS, ["method: max_time_s = 0", "seconds"]),
])
def test_types_are_checked_and_each_error_names_its_place(tmp_path, text, words):
    refused(tmp_path, text, *words)


@pytest.mark.parametrize("text, words", [
    # the model's own checks, reached through the file, keep naming the stop
    ('depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\nevent = "gravity-assist"\n[[stop]]\nbody = "earth"\n',
     ["stop 1 (leg 1's target)", "gravity assist needs a planet"]),
    ('depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\nstay_min_days = 50\nstay_max_days = 20\n[[stop]]\nbody = "earth"\n',
     ["stop 1 (leg 1's target): stay_max_days = 20"]),
    ('depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\nevent = "orbit"\n[[stop]]\nbody = "earth"\n',
     ["stop 1 (leg 1's target): event = 'orbit'"]),
    ('depart = "2029-01-01"\nobjective = "fast"\n' + TWO_STOPS, ["objective = 'fast'"]),
])
def test_the_missions_own_refusals_name_the_file_and_the_stop(tmp_path, text, words):
    refused(tmp_path, text, *words)


def test_an_unknown_body_names_the_file_its_stop_and_the_suggestions(tmp_path):
    path = write(tmp_path, 'depart = "2029-01-01"\n[[stop]]\nbody = "didymos"\n[[stop]]\nbody = "bennnu"\n')
    message = refused(tmp_path, path.read_text(), "stop 2 (leg 2's target): unknown body 'bennnu'", "Bennu")
    assert message.count("stop 2") == 1


@pytest.mark.parametrize("content, name, words", [
    (None, "missing.toml", ["no such file", "sample-return-didymos"]),
    ('depart = "2029-01-01"\n[[stop]\n', "m.toml", ["not valid TOML", "line 2"]),
    (b"\xff\xfe\x00", "m.toml", ["not UTF-8"]),
    ("{}", "m.yaml", ["ends in .toml (or .json)", "'.yaml'"]),
    ("[1, 2]", "m.json", ["an array"]),
])
def test_a_file_that_cannot_be_read_is_one_line(tmp_path, content, name, words):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(InputError) as err:
        mission_from_file(path)
    assert "\n" not in str(err.value)
    for word in words:
        assert word in str(err.value)


def test_a_directory_is_refused(tmp_path):
    (tmp_path / "d.toml").mkdir()
    with pytest.raises(InputError, match="not a regular file"):
        mission_from_file(tmp_path / "d.toml")


def test_a_method_override_does_not_inherit_the_files_settings(tmp_path):
    spec = mission_from_file(write(tmp_path, 'depart = "2029-01-01"\n[method]\ndegree = 9\n' + TWO_STOPS))
    assert spec.make_method().degree == 9 and spec.make_method("hybrid").degree == 9
    # the hybrid's degree is its Bezier shape's; the direct method's would be the collocation's
    with pytest.raises(InputError, match=r"--method direct: the file's \[method\] settings \(degree\) are the hybrid"):
        spec.make_method("direct")
    bare = mission_from_file(write(tmp_path, 'depart = "2029-01-01"\n[method]\nmax_time_s = 9\n' + TWO_STOPS))
    assert isinstance(bare.make_method("direct"), Direct)


def test_mission_from_dict_refuses_a_non_table():
    with pytest.raises(InputError, match="a mission file is a table"):
        mission_from_dict(["didymos"])


def test_solve_passes_the_files_method_and_budget(tmp_path, monkeypatch):
    import esail.mission.solve as solving

    seen = {}
    monkeypatch.setattr(solving, "solve_mission", lambda mission, method, **kw: seen.update(method=method, **kw))
    spec = mission_from_file(write(tmp_path, 'depart = "2029-01-01"\n[method]\nname = "direct"\nmax_time_s = 42\n'
                                             'segments = 35\n' + TWO_STOPS))
    spec.solve()
    assert isinstance(seen["method"], Direct) and seen["method"].segments == 35
    assert seen["max_time_s"] == 42 and seen["joint"] is True
    spec.solve(Hybrid(), max_time_s=7, joint=False)
    assert isinstance(seen["method"], Hybrid) and seen["max_time_s"] == 7 and seen["joint"] is False
