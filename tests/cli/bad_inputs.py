"""The bad-input catalogue: one entry per (command, file kind, mistake), shared by the
test (tests/cli/test_bad_inputs.py) and the mutation script (scripts/bad_inputs.py).

Each case is ``(id, files, argv, exit status, text the single stderr line must hold)``;
``files`` maps a file name to its text, ``argv`` may use ``{name}`` for a file's path and
``{out}`` for the output folder (which must not exist afterwards).
"""

from __future__ import annotations

from importlib import resources

PAPER_ROBOT = resources.files("triswerve.data").joinpath("robots/paper.toml").read_text()
DOORWAY = resources.files("triswerve.data").joinpath("maps/doorway.toml").read_text()
PATH_CSV = "x,y\n0,0\n0.5,0.1\n1,0\n"
TIMED_CSV = "t,x,y,theta\n" + "".join(f"{0.1 * i:.1f},{0.05 * i:.3f},0,0\n" for i in range(20))
LOG = "t,x,y,theta\n" + "".join(f"{0.1 * i:.1f} {0.05 * i:.3f} 0 0\n" for i in range(20))
TABLE = "kappa,np\n0,5\n1,8\n2,12\n"
CONFIG = "[tracker]\nmodel = \"body\"\n"


def _robot(old: str, new: str) -> str:
    assert old in PAPER_ROBOT, old
    return PAPER_ROBOT.replace(old, new, 1)


def _map(old: str, new: str) -> str:
    assert old in DOORWAY, old
    return DOORWAY.replace(old, new, 1)


_MODULE0 = "{ x = 0.15, y = 0.0 }"
_FOOTPRINT = ("footprint = [[0.18666666666666668, 0.0], [-0.09333333333333334, 0.15], "
              "[-0.09333333333333334, -0.15]]")
_PENTAGRAM = ("footprint = [[0.3, 0.0], [-0.243, 0.176], [0.093, -0.285], [0.093, 0.285], "
              "[-0.243, -0.176]]")
_WALL = "vertices = [[1.975, 0.0], [2.025, 0.0], [2.025, 0.8525], [1.975, 0.8525]]"

ROBOT_MUTATIONS = {
    "module-unknown-key": (_MODULE0, "{ x = 0.15, y = 0.0, z = 1.0 }", "modules[0].z"),
    "module-string": (_MODULE0, '{ x = "0.15", y = 0.0 }', "modules[0].x"),
    "module-missing-y": (_MODULE0, "{ x = 0.15 }", "modules[0].y"),
    "module-outside-footprint": (_MODULE0, "{ x = 2.15, y = 0.0 }", "outside the footprint"),
    "modules-coincide": ("{ x = -0.075, y = 0.12990381056766578 }", _MODULE0, "coincide"),
    "footprint-far-away": (_FOOTPRINT, "footprint = [[5.0, 5.0], [5.2, 5.0], [5.1, 5.2]]",
                           "outside the footprint"),
    "footprint-pentagram": (_FOOTPRINT, _PENTAGRAM, "footprint"),
    "footprint-nonconvex": (_FOOTPRINT, "footprint = [[0.3, 0.3], [0.0, 0.0], [0.3, -0.3], "
                                        "[-0.3, -0.3], [-0.3, 0.3]]", "convex"),
    "footprint-string": (_FOOTPRINT, 'footprint = [["1.0", 0.0], [-0.1, 0.15], [-0.1, -0.15]]',
                         "footprint"),
    "footprint-two-points": (_FOOTPRINT, "footprint = [[0.2, 0.0], [-0.1, 0.15]]",
                             "at least 3"),
    "name-nan": ('name = "paper"', "name = nan", "name"),
    "name-number": ('name = "paper"', "name = 3", "name"),
    "wheel-radius-zero": ("wheel_radius = 0.035", "wheel_radius = 0.0", "wheel_radius"),
    "wheel-radius-bool": ("wheel_radius = 0.035", "wheel_radius = true", "wheel_radius"),
    "limit-zero": ("max_body_speed = 1.5", "max_body_speed = 0.0", "limits.max_body_speed"),
    "limit-negative": ("max_yaw_rate = 4.0", "max_yaw_rate = -4.0", "limits.max_yaw_rate"),
    "limit-string": ("max_yaw_rate = 4.0", 'max_yaw_rate = "4.0"', "limits.max_yaw_rate"),
    "limit-inf": ("max_yaw_rate = 4.0", "max_yaw_rate = inf", "limits.max_yaw_rate"),
    "limit-unknown": ("max_yaw_rate = 4.0", "max_yaw_rat = 4.0", "limits.max_yaw_rat"),
    "fraction-above-one": ("reference_fraction = 0.8", "reference_fraction = 1.5",
                           "reference_fraction"),
    "physical-nan": ("body_mass = 4.0", "body_mass = nan", "physical.body_mass"),
    "top-unknown": ('name = "paper"', 'name = "paper"\ncolour = "red"', "colour"),
    "toml-syntax": ('name = "paper"', 'name = "paper', "invalid TOML"),
    "modules-not-array": ("modules = [", "modules = 3\nold_modules = [", "modules"),
    "tiny-yaw-rate": ("max_yaw_rate = 4.0", "max_yaw_rate = 1e-9", "limit of 2,000,000"),
    "tiny-body-accel": ("max_body_accel = 2.0", "max_body_accel = 1e-9", "limit of 2,000,000"),
    "tiny-lateral": ("max_lateral_accel = 2.0", "max_lateral_accel = 1e-320",
                     "limit of 2,000,000"),
}

MAP_MUTATIONS = {
    "ymax-huge": ("ymax = 2.0", "ymax = 1e30", "bounds"),
    "bounds-reversed": ("xmax = 4.0", "xmax = -4.0", "xmin < xmax"),
    "bounds-missing": ("ymax = 2.0", "", "bounds.ymax"),
    "bounds-string": ("ymax = 2.0", 'ymax = "2.0"', "bounds.ymax"),
    "bounds-unknown": ("ymax = 2.0", "ymax = 2.0\nzmax = 1.0", "bounds.zmax"),
    "vertex-string": (_WALL, 'vertices = [["1.975", 0.0], [2.025, 0.0], [2.025, 0.85], '
                             '[1.975, 0.85]]', "obstacles[0].vertices"),
    "vertex-nan": (_WALL, "vertices = [[nan, 0.0], [2.025, 0.0], [2.025, 0.85]]",
                   "obstacles[0].vertices"),
    "obstacle-pentagram": (_WALL, "vertices = [[2.3, 1.0], [1.757, 1.176], [2.093, 0.715], "
                                  "[2.093, 1.285], [1.757, 0.824]]", "self-intersecting"),
    "obstacle-outside": (_WALL, "vertices = [[1.975, -1.0], [2.025, 0.0], [2.025, 0.85]]",
                         "outside the bounds"),
    "obstacle-type": ('type = "polygon"', 'type = "blob"', "obstacles[0].type"),
    "obstacle-unknown": (_WALL, _WALL + "\ncolour = 1", "obstacles[0].colour"),
    "circle-radius": ("radius = 0.2", "radius = -0.2", "obstacles[2].radius"),
    "halfspace-unbounded": ("A = [[1, 0], [-1, 0], [0, 1], [0, -1]]\nb = [2.025, -1.975, 2.0, "
                            "-1.1475]", "A = [[1, 0], [-1, 0]]\nb = [2.025, -1.975]",
                            "unbounded"),
    "top-unknown": ('name = "doorway"', 'name = "doorway"\nscale = 2', "scale"),
    "name-number": ('name = "doorway"', "name = 4", "name"),
    "start-short": ("start = [1.0, 1.0, 0.0]", "start = [1.0, 1.0]", "start"),
    "toml-syntax": ("[bounds]", "[bounds", "invalid TOML"),
    "lattice-too-big": ("xmax = 4.0", "xmax = 5000.0", "lattice cells"),
}

CONFIG_MUTATIONS = {
    "unknown-table": ("[solver]\nx = 1\n", "solver"),
    "tracker-unknown": ("[tracker]\nhorizon = 5\n", "tracker.horizon"),
    "horizon-zero": ("[tracker]\nprediction_horizon = 0\n", "tracker.prediction_horizon"),
    "horizon-float": ("[tracker]\nprediction_horizon = 5.5\n", "tracker.prediction_horizon"),
    "model-bad": ('[tracker]\nmodel = "wheel"\n', "tracker.model"),
    "slack-string": ('[tracker]\nslack_weight = "1e6"\n', "tracker.slack_weight"),
    "slack-nan": ("[tracker]\nslack_weight = nan\n", "tracker.slack_weight"),
    "plant-unknown": ("[plant]\nlag = 1\n", "plant.lag"),
    "plant-negative": ("[plant]\nsubstep = -0.001\n", "plant.substep"),
    "toml-syntax": ("[tracker\n", "invalid TOML"),
}

CSV_MUTATIONS = {
    "nan": ("x,y\n0,0\nnan,1\n", "column 'x'"),
    "inf": ("x,y\n0,0\n1,inf\n", "finite"),
    "overflow": ("x,y\n0,0\n1,1e400\n", "finite"),
    "text": ("x,y\n0,0\n1,abc\n", "expected a number"),
    "underscore": ("x,y\n0,0\n3_0,0\n", "3_0"),
    "t-without-theta": ("t,x,y\n0,0,0\n1,1,0\n", "without 'theta'"),
    "degrees": ("x,y,theta\n0,0,0\n1,0,90\n2,0,180\n", "degrees"),
    "ragged": ("x,y\n0,0\n1\n", "expected 2 values"),
    "empty": ("", "empty file"),
    "header-only": ("x,y\n", "no data rows"),
    "duplicate-column": ("x,y,x\n0,0,0\n1,1,1\n", "appears twice"),
    "missing-columns": ("a,b\n0,0\n1,1\n", "missing columns"),
    "one-point": ("x,y\n1,1\n1,1\n", "at least 2 distinct"),
    "time-backwards": ("t,x,y,theta\n0,0,0,0\n0.2,0.1,0,0\n0.1,0.2,0,0\n", "increasing time"),
    "epoch-ns": ("t,x,y,theta\n" + "".join(f"{1700000000000000000 + i * 10000000},"
                                            f"{0.01 * i},0,0\n" for i in range(50)),
                 "seconds"),
    "jump": ("t,x,y,theta\n" + "".join(f"{0.01 * i:.2f},{0.005 * i + (10 if i >= 50 else 0)},"
                                       "0,0\n" for i in range(100)), "robot's limit"),
    "scaled-1e6": ("x,y\n" + "".join(f"{1e6 * 0.2 * i},0\n" for i in range(20)),
                   "limit of 2,000,000"),
    "speed-on-timed": (TIMED_CSV, "--speed"),
}

LOG_MUTATIONS = {
    "missing-theta": ("t,x,y\n0,0,0\n1,1,0\n", "theta"),
    "text": ("t,x,y,theta\n0,0,0,0\n0.1,a,0,0\n", "expected a number"),
    "nan": ("t,x,y,theta\n0,0,0,0\n0.1,nan,0,0\n", "finite"),
    "underscore": ("t,x,y,theta\n0,0,0,0\n0.1,1_0,0,0\n", "1_0"),
    "backwards": ("t,x,y,theta\n0,0,0,0\n0.2,0.1,0,0\n0.1,0.2,0,0\n", "backwards"),
    "repeat-time": ("t,x,y,theta\n0,0,0,0\n0,0.1,0,0\n0.1,0.2,0,0\n", "repeats"),
    "one-sample": ("t,x,y,theta\n0,0,0,0\n", "at least 2"),
    "empty": ("", "empty"),
    "short-row": ("t,x,y,theta\n0,0,0,0\n0.1,0.1,0\n", "fields"),
}

ANIMATE_MUTATIONS = {
    "missing-theta": ("t,x,y\n0,0,0\n1,1,0\n", "theta"),
    "text": ("t,x,y,theta\n0,0,0,0\n0.1,a,0,0\n", "expected a number"),
    "underscore": ("t,x,y,theta\n0,0,0,0\n0.1,1_0,0,0\n", "1_0"),
    "one-row": ("t,x,y,theta\n0,0,0,0\n", "at least 2"),
    "not-increasing": ("t,x,y,theta\n0,0,0,0\n0,0.1,0,0\n", "does not increase"),
    "empty": ("", "empty"),
    "nan": ("t,x,y,theta\n0,0,0,0\n0.1,nan,0,0\n", "finite"),
}

TABLE_MUTATIONS = {
    "header": ("kappa,horizon\n0,5\n1,8\n", "header"),
    "text": ("kappa,np\n0,5\n1,x\n", "two numbers"),
    "negative-kappa": ("kappa,np\n-1,5\n1,8\n", "kappa"),
    "np-zero": ("kappa,np\n0,0\n1,8\n", "np must"),
    "one-row": ("kappa,np\n0,5\n", "at least 2"),
    "empty": ("", "empty"),
    "ragged": ("kappa,np\n0,5\n1\n", "columns"),
    "underscore": ("kappa,np\n0,5\n1,1_0\n", "two numbers"),
}


def catalogue() -> list[tuple[str, dict[str, str], list[str], int, str]]:
    """Every case of the catalogue (see the module docstring)."""
    cases: list[tuple[str, dict[str, str], list[str], int, str]] = []
    for key, (old, new, text) in ROBOT_MUTATIONS.items():
        spec = "circle" if key.startswith("tiny") else "straight"
        cases.append((f"robot-{key}", {"r.toml": _robot(old, new)},
                      ["trajectory", spec, "--robot", "{r.toml}", "--out", "{out}"], 2, text))
    for key, (old, new, text) in MAP_MUTATIONS.items():
        cases.append((f"map-{key}", {"m.toml": _map(old, new)},
                      ["plan", "--map", "{m.toml}", "--out", "{out}"], 2, text))
    for key, (body, text) in CONFIG_MUTATIONS.items():
        cases.append((f"config-{key}", {"c.toml": body},
                      ["track", "--trajectory", "straight", "--config", "{c.toml}",
                       "--out", "{out}"], 2, text))
    for key, (body, text) in CSV_MUTATIONS.items():
        extra = ["--speed", "0.5"] if key == "speed-on-timed" else []
        cases.append((f"csv-{key}", {"p.csv": body},
                      ["trajectory", "{p.csv}", *extra, "--out", "{out}"], 2, text))
    for key in ("nan", "underscore", "jump", "t-without-theta"):
        body, text = CSV_MUTATIONS[key]
        cases.append((f"track-csv-{key}", {"p.csv": body},
                      ["track", "--trajectory", "{p.csv}", "--out", "{out}"], 2, text))
    for key, (body, text) in LOG_MUTATIONS.items():
        cases.append((f"log-{key}", {"l.csv": body},
                      ["evaluate", "--log", "{l.csv}", "--reference", "straight",
                       "--out", "{out}"],
                      2, text))
    for key, (body, text) in ANIMATE_MUTATIONS.items():
        cases.append((f"animate-{key}", {"l.csv": body},
                      ["animate", "{l.csv}", "--out", "{out}.gif"], 2, text))
    for key, (body, text) in TABLE_MUTATIONS.items():
        cases.append((f"table-{key}", {"t.csv": body},
                      ["fit-horizon", "--table", "{t.csv}", "--out", "{out}"], 2, text))
    options = [
        ("seed-negative", ["track", "--trajectory", "straight", "--seed", "-1"], "--seed"),
        ("horizon-zero", ["track", "--trajectory", "straight", "--horizon", "0"], "--horizon"),
        ("speed-zero", ["track", "--trajectory", "straight", "--speed", "0"], "--speed"),
        ("deviation-nan", ["track", "--trajectory", "straight", "--max-deviation", "nan"],
         "--max-deviation"),
        ("offset-text", ["track", "--trajectory", "straight", "--initial-offset", "a,b,c"],
         "--initial-offset"),
        ("unknown-trajectory", ["track", "--trajectory", "spiral"], "unknown trajectory"),
        ("robot-missing", ["track", "--trajectory", "straight", "--robot", "nope.toml"],
         "no such file"),
        ("video-suffix", ["track", "--trajectory", "straight", "--video", "{out}.txt"],
         "unsupported video format"),
        ("dt-negative", ["trajectory", "straight", "--dt", "-1"], "--dt"),
        ("smooth-negative", ["trajectory", "straight", "--smooth", "-1"], "--smooth"),
        ("plan-resolution", ["plan", "--map", "doorway", "--resolution", "0"], "--resolution"),
        ("plan-bins", ["plan", "--map", "doorway", "--heading-bins", "0"], "--heading-bins"),
        ("plan-start", ["plan", "--map", "doorway", "--start", "1,1"], "--start"),
        ("navigate-speed", ["navigate", "--map", "doorway", "--speed", "-1"], "--speed"),
        ("navigate-seed", ["navigate", "--map", "doorway", "--seed", "-1"], "--seed"),
        ("stress-runs", ["stress", "--runs", "0"], "runs"),
        ("stress-seed", ["stress", "--runs", "1", "--seed", "-1"], "seed"),
        ("fit-np", ["fit-horizon", "--np-min", "9", "--np-max", "3"], "--np-min"),
        ("fit-kappa", ["fit-horizon", "--kappa-max", "-1"], "--kappa-max"),
        ("animate-fps", ["animate", "{l.csv}", "--fps", "0"], "--fps"),
    ]
    for key, argv, text in options:
        files = {"l.csv": LOG} if "{l.csv}" in argv else {}
        out = ["--out", "{out}.gif"] if argv[0] == "animate" else ["--out", "{out}"]
        cases.append((f"option-{key}", files, [*argv, *out], 2, text))
    cases.append(("out-is-a-file", {"f.txt": "x"},
                  ["trajectory", "straight", "--out", "{f.txt}"], 2, "not a folder"))
    cases.append(("out-below-a-file", {"f.txt": "x"},
                  ["trajectory", "straight", "--out", "{f.txt}/res"], 2, "cannot write"))
    return cases
